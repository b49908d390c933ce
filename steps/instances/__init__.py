"""Object instances from the Semantic Gaussians (GaussNav, "Match & Grounding": the candidates).

Modules: params (the ``instances:`` config dataclasses), cluster (DBSCAN per goal label), views
(the training frames that see an instance, ranked by a goal-like view score), store (the
``instances.h5`` format), evaluate (evaluation only: instances against the semantic sensor's
objects), figure (top-down PNG), run (the stage), __main__ (CLI). See docs/instances.md.
"""

from .cluster import ClusterStats, Instance, cluster_instances, dbscan_labels, merge_fragments
from .params import EvaluationParams, InstanceParams, ViewParams
from .store import InstanceSet, InstancesFileError, read_instances, write_instances
from .views import DepthFrame, SensorCamera, ViewScore, rank_views

__all__ = ["ClusterStats", "DepthFrame", "EvaluationParams", "Instance", "InstanceParams", "InstanceSet",
           "InstancesFileError", "SensorCamera", "ViewParams", "ViewScore", "cluster_instances", "dbscan_labels",
           "merge_fragments", "rank_views", "read_instances", "write_instances"]
