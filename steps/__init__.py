"""GaussNav pipeline stages (Gaussian Splatting for Visual Navigation, Instance ImageGoal Navigation).

Each stage has a pure, typed core and a thin command line (``python -m steps.<stage>``).
"""

__version__ = "0.1.0"
