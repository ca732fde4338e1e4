"""Rerun recordings: read back, the engine's history to the last bit, the CLI's --rerun/view."""
import numpy as np
import pandas as pd
import pytest

from analysis import rerun_log
from analysis.cli import main
from analysis.rerun_log import LoggedRun, StudyView, read_recording, write_recording
from analysis.runs import SimulationParams, run_single

DURATION = 10.0


@pytest.fixture(scope="module")
def fm2(elcentro):
    return run_single(SimulationParams(record=str(elcentro), duration=DURATION, model="FM2",
                                       mu_d=0.05, mu_s=0.10))


def _logged(run, id="FM2"):
    return rerun_log.logged_run(id, run.row, run.building, run.history)


def _scalars(table: pd.DataFrame) -> np.ndarray:
    rows = table[table["time"].notna()]
    return np.stack([np.asarray(v, dtype=float) for v in rows["Scalars:scalars"]])


def test_run_is_logged_bit_for_bit(fm2, tmp_path):
    entities = read_recording(write_recording(tmp_path / "run.rrd", [_logged(fm2)]))
    for part in ("ground/acc", "base/disp", "base/vel", "base/friction", "floors/disp",
                 "floors/acc", "phase", "phase/events", "hysteresis/velocity",
                 "hysteresis/displacement", "building/slabs", "building/ground"):
        assert f"/runs/FM2/{part}" in entities, part
    h = fm2.history
    assert np.array_equal(_scalars(entities["/runs/FM2/base/disp"])[:, 0], h["base_disp"])
    floors = np.column_stack([h[f"floor_disp_{i}"] for i in range(1, fm2.building.n + 1)])
    assert np.array_equal(_scalars(entities["/runs/FM2/floors/disp"]), floors)
    slabs = entities["/runs/FM2/building/slabs"]
    assert len(slabs[slabs["time"].notna()]) == len(h["time"])
    properties = entities["/runs/FM2"]
    assert properties["model"][0][0] == "FM2" and properties["mu_s"][0][0] == 0.10


def test_one_text_event_per_transition(fm2, tmp_path):
    entities = read_recording(write_recording(tmp_path / "run.rrd", [_logged(fm2)]))
    events = entities["/runs/FM2/phase/events"]
    assert fm2.row["transitions"] > 0
    assert len(events) == fm2.row["transitions"]
    first = events["TextLog:text"][0][0]
    assert first.startswith("slip") and "m/s" in first   # it starts at rest: the first is a breakaway


def test_several_runs_and_a_study(fm2, tmp_path):
    runs = [_logged(fm2, "a"), _logged(fm2, "b"), _logged(fm2, "c"), _logged(fm2, "d")]
    scatter = pd.DataFrame(dict(model=["FM1", "FM1", "FM2"], im=[0.2, 0.4, 0.2],
                                base_disp_max=[0.01, 0.03, 0.02], top_acc_max=[2.0, 3.0, 2.5]))
    fragility = pd.DataFrame(dict(model="FM2", limit_state="BD>0.05", im=[0.1, 0.5, 1.0],
                                  probability=[0.0, 0.4, 0.9]))
    entities = read_recording(write_recording(tmp_path / "study.rrd", runs,
                                              study=StudyView(scatter, fragility)))
    assert {e.split("/")[2] for e in entities if e.startswith("/runs/")} == set("abcd")
    points = entities["/study/scatter/top_acc_max/FM1"]["Points2D:positions"].dropna().iloc[0]
    assert np.array_equal(np.stack(points), np.float32([[0.2, 2.0], [0.4, 3.0]]))  # Vec2D: f32
    assert "/study/fragility/BD\\>0.05/FM2" in entities   # '>' escaped in the entity path


def test_magnification_is_round_and_keeps_the_picture_in_a_storey(fm2):
    scale = rerun_log.magnification([_logged(fm2)])
    largest = np.max(np.abs(fm2.history["base_disp"] + fm2.history["floor_disp_4"]))
    assert scale * largest <= 1.0 < 2.5 * scale * largest
    assert f"{scale:g}".lstrip("0.")[0] in "125"


def test_cli_records_chosen_cases(elcentro, tmp_path):
    cases = tmp_path / "cases.csv"
    cases.write_text("model,mu_s\nFM1,\nFM2,0.1\nFM3,0.1\n")
    rrd = tmp_path / "cases.rrd"
    assert main(["run", "--cases", str(cases), "--out", str(tmp_path / "r.csv"), "--record",
                 str(elcentro), "--duration", "5", "--rerun", str(rrd),
                 "--rerun-cases", "1,3"]) == 0
    runs = {e.split("/")[2] for e in read_recording(rrd) if e.startswith("/runs/")}
    assert runs == {"row1-FM1", "row3-FM3"}


def test_screenshot(fm2, tmp_path):
    if not rerun_log.LAVAPIPE_ICD.is_file():
        pytest.skip(f"no software Vulkan renderer ({rerun_log.LAVAPIPE_ICD}); "
                    "apt-get install -y mesa-vulkan-drivers libvulkan1")
    rrd = write_recording(tmp_path / "run.rrd", [_logged(fm2)])
    png = tmp_path / "run.png"
    if not rerun_log.screenshot_supported():  # rerun-sdk 0.39, the last for Python 3.10
        with pytest.raises(SystemExit) as stop:
            main(["view", str(rrd), "--screenshot", str(png)])
        assert stop.value.code == 2
        pytest.skip("rerun-sdk < 0.41 has no viewer client to drive: --screenshot says so")
    assert main(["view", str(rrd), "--screenshot", str(png), "--size", "640x400"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image
    picture = matplotlib.image.imread(png)
    assert picture.shape[:2] == (400, 640) and picture.std() > 0.05   # not a blank frame


def test_view_without_display_says_how(tmp_path, monkeypatch, capsys, fm2):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = write_recording(tmp_path / "run.rrd", [_logged(fm2)])
    with pytest.raises(SystemExit) as exit:
        main(["view", str(rrd)])
    assert exit.value.code == 2
    assert "no display" in capsys.readouterr().err
