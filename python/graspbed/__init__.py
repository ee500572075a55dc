"""graspbed for Python: the simulation-in-the-loop grasp testbed, numpy in and out.

The work is done by graspbed's Rust library (the extension module ``graspbed._graspbed``)
on its own threads with the GIL released; see docs/python.md in the repository for the API.
"""

from ._graspbed import (
    ArgumentError,
    AssetError,
    Batched,
    CompareError,
    GraspbedError,
    Gripper,
    InternalError,
    ModelError,
    Object,
    RenderError,
    Scenario,
    ScenarioError,
    __version__,
    batched,
    load_gripper,
    load_object,
    render,
    trial,
)
from ._report import ComparisonReport, Report, compare, run

__all__ = [
    "ArgumentError",
    "AssetError",
    "Batched",
    "CompareError",
    "ComparisonReport",
    "GraspbedError",
    "Gripper",
    "InternalError",
    "ModelError",
    "Object",
    "RenderError",
    "Report",
    "Scenario",
    "ScenarioError",
    "__version__",
    "batched",
    "compare",
    "load_gripper",
    "load_object",
    "render",
    "run",
    "trial",
]
