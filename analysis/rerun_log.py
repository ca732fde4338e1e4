"""Rerun recordings (.rrd) of runs and studies: what a run did, not only its peaks.

Each run goes under /runs/<id>/ on a `time` timeline (s), one row per engine segment end
and per located event, every history sent in bulk with send_columns:

    ground/acc          ground acceleration (m/s^2, scaled)
    base/disp, base/vel base mat displacement (m, rel. ground) and velocity (m/s)
    base/friction       isolator force (N; in stick the force holding the base)
    floors/disp         floor displacements rel. base (m), one series per floor
    floors/acc          absolute floor accelerations (m/s^2), one series per floor
    phase               0 stick, 1 slip; phase/events: a text event at each transition
    hysteresis/velocity, hysteresis/displacement
                        friction / weight against base velocity and displacement (2-D)
    building            base mat and floors as slabs at unit storey height, displaced
                        (rel. ground) by a magnification shared by every run of the file;
                        on a friction pendulum the base rides its curved surface

The run's parameters are properties of /runs/<id>. A study adds /study/scatter/<peak>/<model>
(intensity against peak) and /study/fragility/<limit state>/<model> (fitted curves). Writing
needs no display; `stickslip view` opens the file in the Rerun viewer.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from .buildings import G, Building
from .errors import InputError
from .files import write_atomically

TIMELINE = "time"
RUNS_PER_TAB = 3          # runs side by side in one tab of the blueprint
SLAB = (1.0, 0.08)        # half width and half thickness of a slab, storey heights
MODEL_COLOURS = {"FM1": (70, 150, 230), "FM2": (255, 127, 14), "FM3": (214, 39, 40),
                 "fixed": (127, 127, 127)}
WHITE, GREY, ORANGE, GREEN = (235, 235, 235), (150, 150, 150), (255, 160, 40), (80, 200, 120)
_LEGEND = "FM1 blue, FM2 orange, FM3 red"
PHASES = {0.0: "stick", 1.0: "slip"}


@dataclass(frozen=True)
class LoggedRun:
    """One run to log: its id (an entity path part), parameters, building and history."""
    id: str
    properties: dict
    building: Building
    history: dict[str, np.ndarray]


@dataclass(frozen=True)
class StudyView:
    """A study as a whole: scatter has model, im and peak columns; fragility has model,
    limit_state, im and probability (a fitted curve sampled on a grid)."""
    scatter: pd.DataFrame
    fragility: pd.DataFrame


def write_recording(path, runs: Sequence[LoggedRun], *, study: StudyView | None = None,
                    app_id: str = "stickslip") -> Path:
    """An .rrd with the runs, the study if given, and a blueprint laying out their views."""
    path = Path(path)

    def write(tmp: Path) -> None:
        stream = rr.RecordingStream(app_id, recording_id=path.stem)
        stream.save(tmp, default_blueprint=blueprint(runs, study))
        log_runs(stream, runs)
        if study is not None:
            log_study(stream, study)
        stream.flush()
        stream.disconnect()

    write_atomically(path, write)
    return path


def log_runs(stream_or_path, runs: Sequence[LoggedRun]) -> None:
    """Log every run under /runs/<id>/ to a RecordingStream, or write them to an .rrd path."""
    if not isinstance(stream_or_path, rr.RecordingStream):
        write_recording(stream_or_path, runs)
        return
    scale = magnification(runs)
    for run in runs:
        _log_run(stream_or_path, run, scale)


def _log_run(stream: rr.RecordingStream, run: LoggedRun, scale: float) -> None:
    root, h, n = f"/runs/{run.id}", run.history, run.building.n
    series = _series(stream, root, h["time"])
    stream.log(root, rr.AnyValues(**run.properties), static=True)
    series("ground/acc", h["ground_acc"], ("ground", GREY))
    series("base/disp", h["base_disp"], ("base", WHITE))
    series("base/vel", h["base_vel"], ("base velocity", WHITE))
    series("base/friction", h["friction"], ("friction", ORANGE))
    series("floors/disp", _floors(h, "floor_disp", n), *_floor_series(n))
    series("floors/acc", _floors(h, "floor_acc", n), *_floor_series(n))
    series("phase", h["phase"], ("phase (0 stick, 1 slip)", GREEN))
    _log_transitions(stream, root, h)
    mobilised = h["friction"] / (run.building.total_mass * G)
    colour = MODEL_COLOURS.get(run.properties.get("model"), WHITE)
    for against, column in (("velocity", "base_vel"), ("displacement", "base_disp")):
        _log_trail(stream, f"{root}/hysteresis/{against}", h["time"], h[column], mobilised,
                   colour)
    _log_building(stream, f"{root}/building", h["time"], scale * _displaced(h, n),
                  run.building.radius, scale)


def _series(stream: rr.RecordingStream, root: str, time: np.ndarray):
    """A function logging one (or, 2-D, several) scalar series of a run and naming them."""
    index = [rr.TimeColumn(TIMELINE, duration=time)]

    def send(entity: str, values: np.ndarray, *styles: tuple[str, tuple]) -> None:
        names, colours = zip(*styles) if styles else ((), ())
        stream.log(f"{root}/{entity}", rr.SeriesLines(names=names, colors=colours), static=True)
        stream.send_columns(f"{root}/{entity}", index, rr.Scalars.columns(scalars=values))
    return send


def _floors(h: dict, prefix: str, n: int) -> np.ndarray:
    """The floors' columns side by side: rows x n."""
    if n == 0:
        return np.zeros((len(h["time"]), 0))
    return np.column_stack([h[f"{prefix}_{i}"] for i in range(1, n + 1)])


def _displaced(h: dict, n: int) -> np.ndarray:
    """Base mat and floors displaced rel. the ground: rows x (n + 1)."""
    base = h["base_disp"]
    return base[:, None] + np.column_stack([np.zeros_like(base), _floors(h, "floor_disp", n)])


def _floor_series(n: int) -> list[tuple[str, tuple]]:
    """Floor names and colours, from light blue (floor 1) to red (the top floor)."""
    mix = lambda f: tuple(int(a + f * (b - a)) for a, b in zip((110, 190, 255), (255, 70, 70)))  # noqa: E731
    return [(f"floor {i}", mix((i - 1) / max(n - 1, 1))) for i in range(1, n + 1)]


def _log_transitions(stream: rr.RecordingStream, root: str, h: dict) -> None:
    """A text event at every row where the phase changes: what it became, and the state."""
    at = np.flatnonzero(np.diff(h["phase"])) + 1
    if not len(at):
        return
    text = [f"{PHASES[h['phase'][i]]}: base at {h['base_disp'][i]:+.5f} m, "
            f"{h['base_vel'][i]:+.4f} m/s, friction {h['friction'][i]:+.1f} N" for i in at]
    stream.send_columns(f"{root}/phase/events", [rr.TimeColumn(TIMELINE, duration=h["time"][at])],
                        rr.TextLog.columns(text=text, level=["INFO"] * len(at)))


def _log_trail(stream: rr.RecordingStream, entity: str, time: np.ndarray, x: np.ndarray,
               y: np.ndarray, colour: tuple) -> None:
    """One 2-D point per row; the view shows the points up to the time cursor (the loop so
    far), drawn square."""
    _upright(stream, entity, _extent(x) / _extent(y))
    stream.log(entity, rr.Points2D.from_fields(radii=-1.0, colors=[colour]), static=True)
    stream.send_columns(entity, [rr.TimeColumn(TIMELINE, duration=time)],
                        rr.Points2D.columns(positions=np.column_stack([x, y])))


def _log_building(stream: rr.RecordingStream, entity: str, time: np.ndarray,
                  displaced: np.ndarray, radius: float = math.inf, scale: float = 1.0) -> None:
    """Base mat and floors as slabs at heights 0, 1, .. n, at their (magnified) displacements;
    on a friction pendulum the ground is its concave surface of radius R and the building
    rides up it, by R - sqrt(R^2 - u_b^2), both at the displacements' magnification."""
    rows, slabs = displaced.shape
    lift = scale * _surface(displaced[:, 0] / scale, radius)
    heights = np.arange(slabs, dtype=float)[None, :] + lift[:, None]
    for part in ("ground", "slabs"):
        _upright(stream, f"{entity}/{part}")
    x = np.linspace(-50.0, 50.0, 401) if math.isfinite(radius) else np.array([-50.0, 50.0])
    ground = np.column_stack([x, scale * _surface(x / scale, radius) - 2 * SLAB[1]])
    stream.log(f"{entity}/ground", rr.LineStrips2D([ground], colors=[(120, 90, 60)]), static=True)
    stream.log(f"{entity}/slabs", rr.Boxes2D.from_fields(
        half_sizes=[SLAB] * slabs, colors=[(160, 160, 160)] + [(90, 140, 200)] * (slabs - 1)),
        static=True)
    centres = np.stack([displaced, heights], axis=-1).reshape(-1, 2)
    stream.send_columns(f"{entity}/slabs", [rr.TimeColumn(TIMELINE, duration=time)],
                        rr.Boxes2D.columns(centers=centres).partition([slabs] * rows))


def _surface(u: np.ndarray, radius: float) -> np.ndarray:
    """Height (m) of a pendulum's surface u (m) from its centre (0 on a flat slider); past
    the radius, where no surface is, it stays at R."""
    if not math.isfinite(radius):
        return np.zeros_like(u)
    return radius - np.sqrt(np.maximum(radius * radius - u * u, 0.0))


def _extent(values) -> float:
    return float(np.ptp(values)) or 1.0


def _upright(stream: rr.RecordingStream, entity: str, y_scale: float = 1.0) -> None:
    """Rerun's 2-D y axis points down: draw the entity with y up (scaled by y_scale) in its
    view's frame, keeping the logged values as they are."""
    stream.log(entity, rr.Transform3D(scale=[1.0, -y_scale, 1.0]), static=True)


def magnification(runs: Sequence[LoggedRun], reach: float = 1.0) -> float:
    """A round factor (1, 2 or 5 x 10^k) bringing the largest floor or base displacement
    (rel. ground) of any run to at most `reach` storey heights."""
    largest = max((_largest_displacement(r) for r in runs), default=0.0)
    if largest == 0.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(reach / largest))
    return max(f * decade for f in (1.0, 2.0, 5.0) if f * decade * largest <= reach)


def _largest_displacement(run: LoggedRun) -> float:
    return float(np.max(np.abs(_displaced(run.history, run.building.n))))


# --- studies ---------------------------------------------------------------------------------

def log_study(stream: rr.RecordingStream, study: StudyView) -> None:
    """Intensity against every peak column, per model, as points; fragility curves per limit
    state and model, as lines. Each plot is drawn square (Rerun's 2-D views keep the aspect
    ratio), the logged values are the study's."""
    for peak in scatter_peaks(study.scatter):
        _log_plot(stream, f"/study/scatter/{peak}", study.scatter, "model", peak,
                  lambda xy, **style: rr.Points2D(xy, radii=-3.0, **style))
    for state, rows in study.fragility.groupby("limit_state", sort=False):
        _log_plot(stream, _fragility_entity(state), rows.sort_values("im"), "model",
                  "probability", lambda xy, **style: rr.LineStrips2D([xy], **style))


def _fragility_entity(state) -> str:
    """Limit-state names are free text: escaped, so that spaces and '/' stay in one part."""
    return f"/study/fragility/{rr.escape_entity_path_part(str(state))}"


def scatter_peaks(scatter: pd.DataFrame) -> list[str]:
    return [c for c in scatter.columns if c not in ("model", "im")]


def _log_plot(stream, entity: str, table: pd.DataFrame, by: str, y: str, draw) -> None:
    for key, rows in table.groupby(by, sort=False):
        _upright(stream, f"{entity}/{key}", _extent(table["im"]) / _extent(table[y]))
        xy = rows[["im", y]].to_numpy(dtype=float)
        stream.log(f"{entity}/{key}", draw(xy, colors=[MODEL_COLOURS.get(key, (0, 0, 0))]),
                   static=True)


# --- blueprint -------------------------------------------------------------------------------

def blueprint(runs: Sequence[LoggedRun], study: StudyView | None = None) -> rrb.Blueprint:
    """A study tab first (the overview), then tabs of RUNS_PER_TAB runs side by side; the
    time cursor at the end."""
    tabs = [rrb.Horizontal(*(_run_column(r, magnification(runs)) for r in group),
                           name=" | ".join(r.id for r in group))
            for group in _groups(runs, RUNS_PER_TAB)]
    if study is not None:
        tabs.insert(0, _study_tab(study))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"))


def _groups(items: Sequence, size: int) -> list[Sequence]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _run_column(run: LoggedRun, scale: float) -> rrb.Vertical:
    root = f"/runs/{run.id}"
    plot = lambda name, *entities: rrb.TimeSeriesView(  # noqa: E731
        name=f"{run.id}: {name}", origin=root, contents=[f"$origin/{e}" for e in entities],
        plot_legend=rrb.PlotLegend(corner="RightTop"))
    trail = rrb.VisibleTimeRange(TIMELINE, start=rr.TimeRangeBoundary.infinite(),
                                 end=rr.TimeRangeBoundary.cursor_relative())
    loop = lambda name, against: rrb.Spatial2DView(  # noqa: E731
        name=name, origin=f"{root}/hysteresis", contents=f"$origin/{against}",
        time_ranges=[trail])
    return rrb.Vertical(
        plot("displacement (m)", "base/disp", "floors/disp"),
        plot("acceleration (m/s^2)", "ground/acc", "floors/acc"),
        rrb.Horizontal(rrb.Tabs(plot("friction (N)", "base/friction"), plot("phase", "phase"),
                                rrb.TextLogView(name="phase changes", origin=f"{root}/phase/events")),
                       _building_view(run, root, scale), column_shares=[2.0, 1.0]),
        rrb.Horizontal(loop("F/W vs v_b (m/s)", "velocity"),
                       loop("F/W vs u_b (m)", "displacement")),
        row_shares=[1.0, 1.0, 1.1, 1.2], name=run.id)


def _building_view(run: LoggedRun, root: str, scale: float) -> rrb.Spatial2DView:
    """Fixed bounds (in the view's frame, y down) so that the picture does not jump."""
    n, width = run.building.n, 1.0 + SLAB[0] + 0.2   # displacements reach 1 storey height
    return rrb.Spatial2DView(name=f"building, x{scale:g}", origin=f"{root}/building",
                             visual_bounds=rrb.VisualBounds2D(x_range=[-width, width],
                                                              y_range=[-n - 0.5, 0.5]))


def _study_tab(study: StudyView) -> rrb.Container:
    scatter = [rrb.Spatial2DView(name=f"{peak} vs im ({_LEGEND})", origin=f"/study/scatter/{peak}",
                                 visual_bounds=_bounds(study.scatter, peak))
               for peak in scatter_peaks(study.scatter)]
    fragility = [rrb.Spatial2DView(name=f"P({state}) vs im ({_LEGEND})",
                                   origin=_fragility_entity(state),
                                   visual_bounds=_bounds(rows, "probability"))
                 for state, rows in study.fragility.groupby("limit_state", sort=False)]
    return rrb.Horizontal(rrb.Grid(*scatter), rrb.Grid(*fragility), name="study")


def _bounds(table: pd.DataFrame, y: str) -> rrb.VisualBounds2D:
    """The whole plot in view, with a margin: in the frame of _upright, y is -y * scale."""
    x, scale = table["im"], _extent(table["im"]) / _extent(table[y])
    pad = 0.05 * _extent(x)
    return rrb.VisualBounds2D(x_range=[x.min() - pad, x.max() + pad],
                              y_range=[-table[y].max() * scale - pad,
                                       -table[y].min() * scale + pad])


# --- reading back ----------------------------------------------------------------------------

def read_recording(path) -> dict[str, pd.DataFrame]:
    """Each entity's rows of the .rrd's recording: a `time` column in seconds (absent for
    static data) and one column per component (a list of values per row), in time order."""
    from rerun.chunk import RrdReader
    parts: dict[str, list[pd.DataFrame]] = {}
    for chunk in RrdReader(path).stream():
        table = chunk.to_record_batch().to_pandas().drop(columns="rerun.controls.RowId")
        if TIMELINE in table:
            table[TIMELINE] = table[TIMELINE].dt.total_seconds()
        parts.setdefault(chunk.entity_path, []).append(table)
    return {entity: _in_time_order(pd.concat(tables, ignore_index=True))
            for entity, tables in parts.items()}


def _in_time_order(table: pd.DataFrame) -> pd.DataFrame:
    if TIMELINE not in table:
        return table
    return table.sort_values(TIMELINE, kind="stable").reset_index(drop=True)


# --- the viewer ------------------------------------------------------------------------------

LAVAPIPE_ICD = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")  # Debian mesa-vulkan-drivers


def viewer_binary() -> Path:
    """The viewer executable shipped in rerun-sdk (rerun_cli/rerun), not its Python wrapper."""
    import rerun_cli
    return Path(rerun_cli.__file__).with_name("rerun")


def viewer_command(rrd, *extra: str, port: str = "auto") -> list[str]:
    return [str(viewer_binary()), "--bind", "127.0.0.1", "--port", port, *extra, str(rrd)]


def viewer_environment(software: bool = False) -> dict:
    """The environment for the viewer: analytics off (`rerun analytics disable` is persistent,
    this is for the run only), log notices quiet, software Vulkan (lavapipe) if asked."""
    import os
    env = dict(os.environ, RUST_LOG="error", CI="1")
    if software:
        env["VK_ICD_FILENAMES"] = str(LAVAPIPE_ICD)
    return env


def screenshot(rrd, png, *, size: str = "1280x800", timeout: float = 60.0) -> Path:
    """Render the recording headless (its blueprint, the time cursor at the end) into png.

    Starts the viewer binary on a free local port, waits until the recording has loaded and
    two consecutive frames agree, and ends the viewer by its process id.
    """
    import subprocess
    import time
    from rerun.experimental import ViewerClient

    if not screenshot_supported():
        raise InputError(f"needs rerun-sdk 0.41 or later to drive the viewer (this is "
                         f"{rr.__version__}); open the file in the viewer and save the picture "
                         "there", source="--screenshot")
    port = _free_port()
    viewer = subprocess.Popen(viewer_command(rrd, "--headless", "--window-size", size,
                                             port=str(port)),
                              env=viewer_environment(software=True),
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        client = _connect(ViewerClient, port, viewer, time.monotonic() + timeout)
        end = _loaded_end(client, time.monotonic() + timeout)
        client.set_time(TIMELINE, duration=end * 1e-9, play_state="paused")
        Path(png).write_bytes(_steady_frame(client, time.monotonic() + timeout))
    finally:
        viewer.terminate()
        viewer.wait(timeout=10)
    return Path(png)


def screenshot_supported() -> bool:
    """The viewer client that screenshot() drives came with rerun-sdk 0.41 (Python 3.11+)."""
    from rerun.experimental import ViewerClient
    return hasattr(ViewerClient, "get_state")


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _connect(client_class, port: int, viewer, deadline: float):
    import time
    while True:
        if viewer.poll() is not None:
            raise RuntimeError(f"the viewer exited ({viewer.returncode}): "
                               f"{viewer.stderr.read().decode(errors='replace')[-2000:]}")
        try:
            client = client_class.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            return client
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _loaded_end(client, deadline: float) -> int:
    """The end of the time timeline (ns) once the viewer has loaded the recording."""
    import time
    while time.monotonic() < deadline:
        state = client.get_state()
        ends = [t.end for r in state.recordings for t in r.timelines
                if t.name == TIMELINE and t.end is not None]
        if ends and not state.loading:
            return max(ends)
        time.sleep(0.2)
    raise TimeoutError("the viewer did not load the recording in time")


def _steady_frame(client, deadline: float) -> bytes:
    """A frame equal to the one before it: everything fetched and drawn."""
    import time
    last = client.take_screenshot()
    while time.monotonic() < deadline:
        time.sleep(0.5)
        frame = client.take_screenshot()
        if frame == last:
            return frame
        last = frame
    return last


def logged_run(id: str, row: pd.Series, building: Building, history: dict) -> LoggedRun:
    """A run to log from its results row (the case as it ran and its peaks) and history."""
    properties = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()
                  if not (v is None or (isinstance(v, float) and math.isnan(v)))}
    return LoggedRun(id, properties, building, history)
