"""``graspbed.run`` and ``graspbed.compare`` and the reports they return.

The Rust library runs the trials and hands back the JSON of report.json (``run``) or
compare.json (``compare``); these classes keep that document as it is and add the views a
Python user wants: one flat record per trial, the text table, a pandas DataFrame.
"""

import json

from . import _graspbed

__all__ = ["Report", "ComparisonReport", "run", "compare"]


def _to_pandas(records):
    try:
        import pandas
    except ImportError as e:  # pandas is optional: say how to get it
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    return pandas.json_normalize(records)


class Report:
    """The result of ``graspbed.run``.

    ``json`` is the document ``graspbed run`` writes as report.json; ``records`` holds one
    dict per trial, in the layout of report.json's ``scenarios[].cells[].trials[]`` with the
    cell's ``scenario``, ``policy`` and ``model`` added; ``summaries`` one dict per cell.
    """

    def __init__(self, document, table):
        self.json = document
        self.table = table

    @property
    def scenarios(self):
        return self.json["scenarios"]

    @property
    def records(self):
        out = []
        for s in self.json["scenarios"]:
            for c in s["cells"]:
                for t in c["trials"]:
                    out.append(
                        {"scenario": s["name"], "policy": c["policy"], "model": c["model"], **t}
                    )
        return out

    @property
    def summaries(self):
        return [
            {"scenario": s["name"], "policy": c["policy"], "model": c["model"], **c["summary"]}
            for s in self.json["scenarios"]
            for c in s["cells"]
        ]

    @property
    def failed_scenarios(self):
        """Names of the scenarios whose [expect] block failed (judged runs only)."""
        return [s["name"] for s in self.json["scenarios"] if s["unmet"]]

    def to_pandas(self):
        """The records as a pandas DataFrame (nested fields flattened with dots)."""
        return _to_pandas(self.records)

    def __str__(self):
        return self.table

    def __repr__(self):
        n = len(self.records)
        return f"<graspbed.Report: {len(self.scenarios)} scenario(s), {n} trial(s)>"


class ComparisonReport:
    """The result of ``graspbed.compare``.

    ``json`` is the document ``graspbed compare`` writes as compare.json (``rows`` per
    scenario and cell, ``overall`` pooled); ``records`` holds one dict per trial (the cell's
    ``scenario``, ``policy``, ``model`` and the trial's held, task_success, affordance_hit,
    predicted_hit, failure and timings).
    """

    def __init__(self, document, cells, table):
        self.json = document
        self._cells = cells
        self.table = table

    @property
    def rows(self):
        return self.json["rows"]

    @property
    def overall(self):
        return self.json["overall"]

    @property
    def records(self):
        return [
            {"scenario": c["scenario"], "policy": c["policy"], "model": c["model"], **t}
            for c in self._cells
            for t in c["trials"]
        ]

    def to_pandas(self):
        """The records as a pandas DataFrame."""
        return _to_pandas(self.records)

    def __str__(self):
        return self.table

    def __repr__(self):
        return f"<graspbed.ComparisonReport: {len(self.rows)} cell(s)>"


def run(scenario, model=None, policy=None, trials=None, seed=None, threads=None,
        model_timeout=30.0):
    """Runs scenarios as ``graspbed run`` does and returns a :class:`Report`.

    ``scenario``: a :class:`graspbed.Scenario`, a scenario file or folder, or a list of them.
    ``model``: a SPEC string (``"oracle"``, ``"learned"``, ``"http://..."``), a callable
    ``f(points: ndarray[N, 3] float32, instruction: str) -> ndarray[N]`` or
    ``graspbed.batched(f)``; default each scenario's own. ``policy``: a shipped policy's name,
    an outside planner's SPEC (``"external:python3 planner.py"``, ``"http://..."``) or a
    callable ``f(request: dict) -> dict`` speaking docs/policy-protocol.md (arrays as numpy
    arrays). ``policy``, ``trials`` and ``seed`` override the scenario's; ``threads`` sizes
    the thread pool (default: one per core). A Python model's or planner's call that takes
    longer than ``model_timeout`` seconds fails its trial.
    """
    document, table = _graspbed.run(
        scenario, model, policy, trials, seed, threads, model_timeout
    )
    return Report(json.loads(document), table)


def compare(scenario, policies, models=None, trials=75, threads=None, model_timeout=30.0):
    """Compares ``policies`` x ``models`` on paired trials as ``graspbed compare`` does and
    returns a :class:`ComparisonReport`. ``policies`` and ``models`` are lists of names, SPEC
    strings and callables (default models: each scenario's own)."""
    if isinstance(policies, str) or callable(policies):
        policies = [policies]
    document, cells, table = _graspbed.compare(
        scenario, list(policies), models, trials, threads, model_timeout
    )
    return ComparisonReport(json.loads(document), json.loads(cells), table)
