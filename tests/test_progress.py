"""Progress displays: redrawn in place (\\r) on a terminal only; a file or a pipe gets one
line per update."""
import io
import sys

import pytest

from analysis.cli import _progress_bar
from analysis.runs import LaunchReport
from analysis.study.cli import ProgressBar
from analysis.study.run import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def study_updates(stream, monkeypatch) -> str:
    monkeypatch.setattr(sys, "stderr", stream)
    bar = ProgressBar()
    for done in (10, 20, 30):
        bar(Progress(done, 30, 1.0, done))
    bar.close()
    return stream.getvalue()


def paper_updates(stream, monkeypatch) -> str:
    monkeypatch.setattr(sys, "stderr", stream)
    for index in (1, 2, 3):
        _progress_bar(LaunchReport(index, 3, "paper-4story", 5, 1, 0.1))
    return stream.getvalue()


@pytest.mark.parametrize("updates, word", [(study_updates, "simulations ["),
                                           (paper_updates, "launches [")])
def test_a_file_gets_one_line_per_update(updates, word, monkeypatch):
    text = updates(io.StringIO(), monkeypatch)
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 3 and all(line.startswith(word) for line in lines), text
    assert lines[-1].split("] ")[1].split()[0] in ("30/30", "3/3")  # the last state, whole
    assert text.endswith("\n")


@pytest.mark.parametrize("updates, word", [(study_updates, "simulations ["),
                                           (paper_updates, "launches [")])
def test_a_terminal_redraws_one_line(updates, word, monkeypatch):
    text = updates(Terminal(), monkeypatch)
    assert text.count("\r" + word) == 3 and text.count("\n") == 1 and text.endswith("\n")
