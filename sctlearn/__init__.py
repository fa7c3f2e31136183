"""sctlearn — learn Shared Control Template (SCT) skills from robot demonstrations.

The pipeline (one arrow = one subpackage)::

    demos --io--> Demonstration --segment--> segments --fit--> ranked constraint models
    skills (YAML) --sct--> constrained end-effector targets --sim--> simulated EDAN trials
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sctlearn")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
