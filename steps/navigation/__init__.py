"""The navigation stage: an agent over a split's episodes, on either simulator backend.

    python -m steps.navigation --episodes-root DIR --split val --scene-dir DIR --out-metrics CSV
                               --out-trajectories CSV [--scene S] [--agent oracle] [config args]

:mod:`.runner` drives any :class:`steps.sim.interface.Agent` and writes the episode and trajectory
tables; agents come from :func:`steps.agents.make_agent` with the scene's artifacts.
"""
