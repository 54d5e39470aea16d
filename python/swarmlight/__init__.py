"""swarmlight from Python: fly formation scenarios and drone light shows, get NumPy arrays.

The simulator is the Rust crate ``swarmlight``; this package calls it in-process with the
GIL released. The same files, checks and messages as the command line::

    import swarmlight as sl
    sc = sl.Scenario.from_toml("assets/scenarios/hexagon_line.toml")
    r = sl.run(sc.with_(**{"controller.k1": 0.3}), keep_positions=True)
    r.metrics["t5_s"], r.telemetry["max_error_m"], r.positions.shape

Errors are :class:`ConfigError` (a file or override that the checks refuse, with the
CLI's ``file:line: key`` message), :class:`BackendError` (a backend that cannot be had or
a run that diverged) and :class:`UnsafeShow` (a show that breaks a safety limit, when
asked to raise).
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Union

from . import _swarmlight as _ext

__all__ = [
    "Scenario",
    "Run",
    "Report",
    "ShowResult",
    "run",
    "validate",
    "show",
    "sweep",
    "envelope",
    "compare",
    "Rows",
    "SwarmlightError",
    "ConfigError",
    "BackendError",
    "UnsafeShow",
    "__version__",
]

SwarmlightError = _ext.SwarmlightError
ConfigError = _ext.ConfigError
BackendError = _ext.BackendError
UnsafeShow = _ext.UnsafeShow
__version__: str = _ext.__version__

PathLike = Union[str, "os.PathLike[str]"]


class Scenario:
    """A scenario or show file's text and where it lives (relative paths inside it resolve
    from there). Build one with :meth:`from_toml` or :meth:`from_dict`; :meth:`with_`
    returns a changed copy. Nothing is flown until :func:`run` or :func:`show`."""

    def __init__(self, text: str, path: PathLike = "<scenario>.toml") -> None:
        self.text = text
        self.path = os.fspath(path)

    @classmethod
    def from_toml(cls, path: PathLike) -> "Scenario":
        """Reads the TOML file at ``path`` (a scenario or a show)."""
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as f:
                return cls(f.read(), p)
        except OSError as e:
            raise ConfigError(f"{p}: {e.strerror or e}") from None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], path: PathLike = "<dict>.toml") -> "Scenario":
        """The scenario whose TOML file would hold ``d`` (sections as nested dicts);
        ``path`` is where relative paths inside resolve from."""
        return cls(_ext.toml_of_json(json.dumps(d)), path)

    def with_(self, **overrides: Any) -> "Scenario":
        """A copy with dotted keys set, e.g. ``sc.with_(**{"controller.k1": 0.3})``.
        Checked as the file is: a bad key or value raises :class:`ConfigError` naming it."""
        out = Scenario(_ext.with_overrides(self.text, self.path, json.dumps(overrides)), self.path)
        try:
            out.check()
        except ConfigError as e:
            # Say which value came from here, not from the file (its line holds it now).
            named = [k for k in overrides if f"`{k}`" in str(e)]
            if named:
                raise ConfigError(
                    f"{e} (the value set by with_({named[0]}=...), not the file's)"
                ) from None
            raise
        return out

    def check(self) -> Dict[str, Any]:
        """Parses and checks the scenario (as ``swarmlight check``); returns its name,
        drones, duration, warnings and description. Shows are checked by :func:`validate`."""
        if _is_show(self.text):
            return {"name": self.name, "show": True}
        return json.loads(_ext.describe(self.text, self.path))

    @property
    def name(self) -> str:
        """The file's ``name`` (or its file name)."""
        for line in self.text.splitlines():
            s = line.strip()
            if s.startswith("name") and "=" in s:
                v = s.split("=", 1)[1].strip()
                if v.startswith('"'):
                    return v.split('"')[1]
        return os.path.splitext(os.path.basename(self.path))[0]

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, path={self.path!r})"


def _is_show(text: str) -> bool:
    return "[[scene]]" in text or "[timeline]" in text


def _scenario(s: Union[Scenario, PathLike]) -> Scenario:
    return s if isinstance(s, Scenario) else Scenario.from_toml(s)


class Run:
    """What :func:`run` flew.

    Attributes:
        metrics: the ``metrics.json`` fields, a dict.
        telemetry: column name to NumPy array (the ``telemetry.csv`` columns, its values).
        positions: an array of shape (samples, N, 3) at the telemetry instants, m, or None
            unless ``keep_positions=True``.
        times: the instants of ``positions``, s, or None.
        notice: what ``backend="auto"`` chose and why, or None.
    """

    def __init__(self, scenario: Scenario, metrics: Dict[str, Any], telemetry: Dict[str, Any],
                 positions: Any, times: Any, notice: Optional[str]) -> None:
        self.scenario = scenario
        self.metrics = metrics
        self.telemetry = telemetry
        self.positions = positions
        self.times = times
        self.notice = notice

    def frames(self, out: Optional[PathLike] = None, fps: Optional[float] = None,
               size: Optional[str] = None, at: Optional[float] = None) -> Any:
        """Renders this run's scenario as ``swarmlight run --frames`` does (flown again,
        the same flight on the CPU) into ``out/frames`` (default a new temporary folder).

        Returns the PNG paths in order; with ``at=t`` (s) the frame nearest ``t`` as an
        (H, W, 3) uint8 array instead. ``fps`` and ``size`` ("WxH") override the file's
        ``[render]``. Needs a GPU adapter (Mesa's lavapipe works)."""
        import glob
        import tempfile

        folder = os.fspath(out) if out is not None else tempfile.mkdtemp(prefix="swarmlight-frames-")
        duration = self.metrics.get("sim_time_s")
        backend = self.metrics.get("backend")
        if backend not in ("cpu", "cpu-serial", "gpu"):
            backend = "auto"
        n = _ext.frames(self.scenario.text, self.scenario.path, folder, backend, duration, fps,
                        size, False)
        paths = sorted(glob.glob(os.path.join(folder, "frames", "frame_*.png")))[:n]
        if at is None:
            return paths
        if fps is not None:
            rate = fps
        elif duration and len(paths) > 1:
            rate = (len(paths) - 1) / duration
        else:
            rate = 1.0
        k = min(max(int(round(at * rate)), 0), len(paths) - 1)
        return _ext.read_png(paths[k])

    def telemetry_df(self) -> Any:
        """The telemetry as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.telemetry)

    def __repr__(self) -> str:
        m = self.metrics
        return (f"Run({m.get('scenario')!r}: {m.get('drones')} drones on {m.get('backend')}, "
                f"t5 = {m.get('t5_s')} s, steady state {m.get('steady_state_error_m')} m)")


def run(scenario: Union[Scenario, PathLike], backend: Optional[str] = None,
        duration: Optional[float] = None, progress: bool = True,
        keep_positions: bool = False) -> Run:
    """Flies a scenario as ``swarmlight run`` does, without writing files.

    Args:
        scenario: a :class:`Scenario` or the path of a scenario file.
        backend: None (the file's ``[sim] backend``, else ``"auto"``, as ``swarmlight run``),
            ``"auto"`` (the faster for this swarm: the GPU on a hardware adapter from 5,000
            drones, else the CPU), ``"cpu"``, ``"cpu-serial"`` or ``"gpu"``.
        duration: seconds to fly instead of the file's ``sim.duration_s``.
        progress: show the progress bar on the terminal.
        keep_positions: also keep every drone's position at the telemetry instants.

    The GIL is released while it flies; Ctrl-C raises KeyboardInterrupt at the next
    telemetry instant.
    """
    sc = _scenario(scenario)
    metrics, tel, pos, times, notice = _ext.run(sc.text, sc.path, backend, duration, progress,
                                                keep_positions)
    if pos is not None:
        # The telemetry has no row at the very end; its instants are the first samples
        # (slices are views: no copy).
        n = len(tel["time_s"])
        pos, times = pos[:n], times[:n]
    return Run(sc, json.loads(metrics), dict(tel), pos, times, notice)


class Report:
    """A safety report (``plan`` or ``flight``): ``ok`` when every limit holds, ``items``
    one dict per limit (name, limit, worst, drones, time_s, ok)."""

    def __init__(self, d: Dict[str, Any]) -> None:
        self._d = d
        self.source: str = d["source"]
        self.items: List[Dict[str, Any]] = d["items"]

    @property
    def ok(self) -> bool:
        """Whether every limit holds (a flight over a limit but within the drone's own
        envelope counts as holding, as in the CLI's verdict)."""
        return all(i["ok"] or (i.get("envelope") is not None and i["worst"] <= i["envelope"])
                   for i in self.items)

    def failures(self) -> List[Dict[str, Any]]:
        """The items that fail."""
        return [i for i in self.items if not i["ok"]]

    def to_dict(self) -> Dict[str, Any]:
        """The report as ``safety.json`` holds it."""
        return dict(self._d)

    def __repr__(self) -> str:
        bad = ", ".join(i["name"] for i in self.failures()) or "none"
        return f"Report({self.source}: ok={self.ok}, failing: {bad})"


class ShowResult:
    """What :func:`validate` or :func:`show` found: ``plan`` (a summary dict), ``reports``
    (the plan's and, when flown, the flight's :class:`Report`), ``metrics`` (flown only)."""

    def __init__(self, plan: Dict[str, Any], reports: List[Report],
                 metrics: Optional[Dict[str, Any]] = None) -> None:
        self.plan = plan
        self.reports = reports
        self.metrics = metrics
        self.verdict: Optional[Dict[str, Any]] = None
        self.impacts: List[Dict[str, Any]] = []

    @property
    def ok(self) -> bool:
        """Whether every report holds (and, over seeds, no seed fails the verdict)."""
        seeds_ok = self.verdict is None or self.verdict.get("failed", 0) == 0
        return seeds_ok and all(r.ok for r in self.reports)

    @property
    def items(self) -> List[Dict[str, Any]]:
        """Every report's items, each with its ``source``."""
        return [dict(i, source=r.source) for r in self.reports for i in r.items]

    def to_dict(self) -> Dict[str, Any]:
        """Plan summary, reports and metrics as plain dicts."""
        return {"plan": self.plan, "reports": [r.to_dict() for r in self.reports],
                "metrics": self.metrics, "verdict": self.verdict}

    def __repr__(self) -> str:
        p = self.plan
        return (f"ShowResult({p.get('name')!r}: {p.get('drones')} drones, "
                f"{p.get('duration_s', 0):.1f} s, ok={self.ok})")


def _raise_if(res: ShowResult, raise_unsafe: bool) -> ShowResult:
    if raise_unsafe and not res.ok:
        bad = "; ".join(f"{r.source} {i['name']}: {i['worst']:.3f} (limit {i['limit']})"
                        for r in res.reports for i in r.failures())
        if res.verdict is not None and res.verdict.get("failed"):
            bad = "; ".join(x for x in (bad, f"{res.verdict['failed']} of "
                                        f"{res.verdict['seeds']} seeds fail the verdict") if x)
        raise UnsafeShow(f"{res.plan.get('name')}: {bad}")
    return res


def _source(s: Union[Scenario, PathLike]) -> "tuple[Optional[str], str]":
    """A show's (text, path): a :class:`Scenario`'s text, or a path read by the crate (so a
    ``.skyc``, a CSV zip or a CSV folder opens as ``swarmlight show PATH`` opens it)."""
    if isinstance(s, Scenario):
        return s.text, s.path
    return None, os.fspath(s)


def _world(wind: Optional[List[float]] = None, wind_at: Optional[float] = None,
           turbulence: Optional[str] = None, position_error: Optional[str] = None,
           site: Optional[PathLike] = None, keep_plan: bool = False) -> str:
    """The CLI's world flags (``--wind``, ``--wind-at``, ``--turbulence``,
    ``--position-error``, ``--site``, ``--keep-plan``) as the extension takes them."""
    d: Dict[str, Any] = {"keep_plan": bool(keep_plan)}
    if wind is not None:
        d["wind"] = [float(x) for x in wind]
    if wind_at is not None:
        d["wind_at"] = float(wind_at)
    if turbulence is not None:
        d["turbulence"] = turbulence
    if position_error is not None:
        d["position_error"] = position_error
    if site is not None:
        d["site"] = os.fspath(site)
    return json.dumps(d)


def validate(show_file: Union[Scenario, PathLike], raise_unsafe: bool = False,
             **world: Any) -> ShowResult:
    """Plans a show and checks the plan, as ``swarmlight validate``; with
    ``raise_unsafe=True`` a broken limit raises :class:`UnsafeShow` instead.

    ``show_file`` is a :class:`Scenario` or a path (a show file, a ``.skyc``, a CSV zip or
    folder). The keywords are the CLI's world flags: ``wind=[x, y, z]`` (m/s),
    ``wind_at`` (m), ``turbulence``, ``position_error``, ``site`` (a site file) and
    ``keep_plan``."""
    text, path = _source(show_file)
    plan, rep = _ext.validate(text, path, _world(**world))
    return _raise_if(ShowResult(json.loads(plan), [Report(json.loads(rep))]), raise_unsafe)


def show(show_file: Union[Scenario, PathLike], seeds: int = 1, backend: str = "auto",
         progress: bool = True, raise_unsafe: bool = False,
         workers: Optional[int] = None, **world: Any) -> ShowResult:
    """Plans, checks and flies a show, as ``swarmlight show`` (no files written); the
    result holds the plan's and the flight's reports, the flight's metrics and, where drones
    fell, ``result.impacts`` (where, and how far from the nearest audience area).

    With ``seeds > 1`` it gives the verdict over seeds instead, as ``show --seeds N``: the
    show's seed and the next ``seeds - 1`` of its world on ``backend`` (``workers`` at a
    time on the CPU, one at a time on the GPU), in
    ``result.verdict`` (closest approach over seeds, breaches, collisions, every seed); the
    result is ok when the plan holds and no seed fails. The keywords are the world flags of
    :func:`validate`."""
    text, path = _source(show_file)
    w = _world(**world)
    if seeds > 1:
        plan, prep, v = _ext.verdict(text, path, seeds, w, backend, workers)
        res = ShowResult(json.loads(plan), [Report(json.loads(prep))])
        res.verdict = json.loads(v)
        return _raise_if(res, raise_unsafe)
    plan, prep, frep, metrics, impacts = _ext.fly_show(text, path, w, backend, progress)
    res = ShowResult(json.loads(plan), [Report(json.loads(prep)), Report(json.loads(frep))],
                     json.loads(metrics))
    res.impacts = json.loads(impacts)
    return _raise_if(res, raise_unsafe)


def envelope(show_file: Union[Scenario, PathLike], seeds: int = 20,
             speeds: "tuple[float, float, float]" = (0.0, 16.0, 1.0),
             from_deg: Optional[float] = None, out: Optional[PathLike] = None,
             backend: str = "auto", workers: Optional[int] = None,
             **world: Any) -> Dict[str, Any]:
    """The wind envelope, as ``swarmlight envelope``: plans the show once for its file's
    wind, then flies mean winds from 8 directions (or ``from_deg``, degrees clockwise from
    north) at speeds ``lo..=hi`` by ``step`` m/s at the reference height (``wind_at``), up
    to ``seeds`` seeds a cell (a cell stops at its first failing seed, a direction at its
    first failing speed).

    Writes ``envelope.json``, ``envelope.md``, ``envelope.png`` (and ``site.png`` with a
    site) and the cells into ``out`` (default a new temporary folder; a rerun into the same
    folder reads finished cells back). Returns ``envelope.json`` as a dict, with
    ``"folder"``: per direction ``highest_holding_mps``, ``first_failing_mps``, what failed,
    every cell with its Clopper–Pearson bound. The keywords are the world flags of
    :func:`validate` but ``wind`` (the envelope varies it)."""
    import tempfile

    folder = os.fspath(out) if out is not None else tempfile.mkdtemp(prefix="swarmlight-envelope-")
    text, path = _source(show_file)
    lo, hi, step = speeds
    e = json.loads(_ext.envelope(text, path, folder, seeds, (float(lo), float(hi), float(step)),
                                 from_deg, _world(**world), backend, workers))
    e["folder"] = folder
    return e


class Rows(list):
    """A list of dicts, one a row, with :meth:`df` for a pandas DataFrame."""

    def df(self) -> Any:
        """The rows as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(list(self))


def _toml_value(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


def sweep(base: Union[Scenario, PathLike], params: Mapping[str, List[Any]],
          out: Optional[PathLike] = None, workers: Optional[int] = None,
          name: str = "python_sweep") -> Rows:
    """Flies every combination of ``params`` over ``base``, as ``swarmlight sweep`` does.

    Args:
        base: the scenario or show to vary (a :class:`Scenario` or a path).
        params: parameter name to its values: a dotted key of the base file
            (``"controller.k1"``) or a sweep parameter (``seed``, ``wind_mps``, ...).
        out: the sweep's folder (manifest, ``runs/00000`` ..., summary); default a new
            temporary folder.
        workers: runs at a time (default one per core).

    Returns one row per run: its index, parameters and result (``result.json``); the
    summary points are in ``rows.points``. Runs that failed are in ``rows.failed``.
    """
    import tempfile

    sc = _scenario(base)
    folder = os.fspath(out) if out is not None else tempfile.mkdtemp(prefix="swarmlight-sweep-")
    os.makedirs(folder, exist_ok=True)
    base_path = sc.path
    if not os.path.isfile(base_path) or open(base_path, encoding="utf-8").read() != sc.text:
        base_path = os.path.join(folder, "base.toml")
        with open(base_path, "w", encoding="utf-8") as f:
            f.write(sc.text)
    lines = [f"name = {json.dumps(name)}", f"base = {json.dumps(os.path.abspath(base_path))}",
             "", "[parameters]"]
    for k, vs in params.items():
        lines.append(f"{json.dumps(k)} = [{', '.join(_toml_value(v) for v in vs)}]")
    sweep_file = os.path.join(folder, "sweep_file.toml")
    with open(sweep_file, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    d = json.loads(_ext.sweep(sweep_file, folder, workers))
    rows = Rows()
    for r in d["results"]:
        e = r.get("entry", {})
        row = {"index": e.get("index"), **{k: v for k, v in e.get("params", [])}}
        row.update({k: v for k, v in r.items() if k != "entry"})
        rows.append(row)
    rows.points = d["points"]  # type: ignore[attr-defined]
    rows.failed = d["failed"]  # type: ignore[attr-defined]
    rows.folder = folder  # type: ignore[attr-defined]
    return rows


def compare(out: Optional[PathLike] = None, quick: bool = False,
            seeds: Optional[List[int]] = None, sizes: Optional[List[int]] = None) -> Rows:
    """Flies the seed's comparison, PH vs consensus (CB) vs distributed MPC, as
    ``swarmlight compare`` does (``comparison.md``, ``.json`` and plots in ``out``,
    default a new temporary folder).

    Returns one row per gain set and controller: ``gain_set``, ``controller``, the gains,
    and each metric's median, min and max over the seeds (``t5_s``, ``t5_s_min``, ...).
    The whole ``comparison.json`` is in ``rows.comparison``.
    """
    import tempfile

    folder = os.fspath(out) if out is not None else tempfile.mkdtemp(prefix="swarmlight-compare-")
    d = json.loads(_ext.compare(folder, quick, seeds, sizes))
    rows = Rows()
    for gain_set, results in d["gain_sets"]:
        for r in results:
            row: Dict[str, Any] = {"gain_set": gain_set, "controller": r["controller"], **r["gains"]}
            for name, s in r["summary"].items():
                if isinstance(s, dict):
                    row[name] = s.get("median")
                    row[name + "_min"] = s.get("min")
                    row[name + "_max"] = s.get("max")
            rows.append(row)
    rows.comparison = d  # type: ignore[attr-defined]
    rows.folder = folder  # type: ignore[attr-defined]
    return rows
