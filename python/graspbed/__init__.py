"""graspbed for Python: the simulation-in-the-loop grasp testbed, numpy in and out.

The work is done by graspbed's Rust library (the extension module ``graspbed._graspbed``)
on its own threads with the GIL released; see docs/python.md in the repository for the API.
"""

# Pure Python, so importable without the extension; the module is callable:
# graspbed.serve(predict, ...) serves predict (graspbed.serve.serve is the same function).
from . import serve

try:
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
except ImportError as _missing:
    # The checkout's python/ folder without the built extension: graspbed.serve and
    # graspbed.datasets are pure Python and still import; the rest says what is missing.
    _reason = _missing

    def __getattr__(name):
        raise ImportError(
            f"graspbed.{name} needs the compiled extension graspbed._graspbed, which did not "
            f"import ({_reason}); build and install the package with `pip install ./python` "
            "or `maturin develop -m python/Cargo.toml`"
        )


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
    "serve",
    "trial",
]
