"""PDF reports: A4 landscape pages drawn with matplotlib (no display needed)."""
from __future__ import annotations

from typing import Iterable

PAGE = (11.69, 8.27)   # A4 landscape, inches
COLOURS = {"FM1": "tab:blue", "FM2": "tab:orange", "FM3": "tab:red", "fixed": "tab:gray"}


def write_pages(path, pages: Iterable) -> None:
    """Each matplotlib figure of pages becomes a page of the PDF at path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages
    with PdfPages(path) as pdf:
        for page in pages:
            pdf.savefig(page)
            plt.close(page)


def figure(title: str, rows: int = 1, cols: int = 1, **kw):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(rows, cols, figsize=PAGE, squeeze=False, **kw)
    fig.suptitle(title, fontsize=12)
    return fig, axes


def text_page(title: str, lines: list[str]):
    fig, axes = figure(title)
    axes[0, 0].axis("off")
    fig.text(0.06, 0.88, "\n".join(lines), va="top", ha="left", fontsize=9.5, family="monospace")
    return fig
