"""robotctl: a MuJoCo experiment harness for joint-space control of robot arms.

>>> import robotctl
>>> result = robotctl.run("configs/asinh.yaml", write=False)
>>> result.metrics[["controller", "l2_deg", "final_error_deg"]]
"""

__version__ = "0.1.0"

from robotctl.errors import RobotctlError  # noqa: E402
from robotctl.runner import RunResult, run  # noqa: E402
from robotctl.spec import Spec, load_spec  # noqa: E402

__all__ = ["RobotctlError", "RunResult", "Spec", "load_spec", "run", "__version__"]
