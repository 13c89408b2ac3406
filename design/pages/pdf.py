"""What every review page shares: A4 pages into one PDF written atomically, text tables, wrapped paragraphs.

Tables are text (pdftotext finds the numbers), every axis carries its unit, pages are A4, and the PDFs carry
no dates, so rebuilding with nothing changed gives byte-identical files.
"""

from __future__ import annotations

import io
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from ..atomic import atomic_write_bytes  # noqa: E402
from ..fit.paper import PAPER_FIXED_PID  # noqa: E402
from ..runtime.contract import GAIN_LABELS  # noqa: E402

A4 = (8.27, 11.69)


GAIN_LABEL = GAIN_LABELS


RC = {"pdf.fonttype": 42, "font.size": 8, "axes.titlesize": 9, "axes.labelsize": 8, "legend.fontsize": 7,
       "xtick.labelsize": 7, "ytick.labelsize": 7, "figure.dpi": 100}


METADATA = {"Creator": None, "Producer": None, "CreationDate": None}


class Pdf:
    """PdfPages into memory, written atomically on close; page count kept."""

    def __init__(self, path: Path, title: str):
        self.path, self.buffer, self.pages = Path(path), io.BytesIO(), 0
        self.pdf = PdfPages(self.buffer, metadata={**METADATA, "Title": title})

    def save(self, fig):
        self.pdf.savefig(fig)
        plt.close(fig)
        self.pages += 1

    def close(self):
        self.pdf.close()
        atomic_write_bytes(self.path, self.buffer.getvalue())


def text_pages(doc: Pdf, title: str, lines: list[str], size: float = 7.0, width: int = 118):
    """Monospace text over as many pages as it needs: long lines wrapped (continuations
    indented), as many lines per page as fit between the title and the bottom margin."""
    wrapped = []
    for line in lines:
        indent = " " * min(len(line) - len(line.lstrip()) + 4, 40)
        wrapped += textwrap.wrap(line, width, subsequent_indent=indent, drop_whitespace=False) or [""]
    fit = lambda sz: int((0.935 - 0.04) * A4[1] * 72 / (sz * 1.2 * 1.03))  # noqa: E731  (line spacing 1.2)
    # a few lines over a page: a slightly smaller font rather than a page of three lines
    sizes = [round(float(sz), 1) for sz in np.arange(size, 6.19, -0.2)]
    fewest = len(_paginate(wrapped, fit(sizes[-1])))
    size = next(sz for sz in sizes if len(_paginate(wrapped, fit(sz))) == fewest)
    for k, (start, end) in enumerate(_paginate(wrapped, fit(size))):
        fig = plt.figure(figsize=A4)
        fig.text(0.06, 0.965, title + (" (continued)" if k else ""), fontsize=12, weight="bold", va="top")
        fig.text(0.06, 0.935, "\n".join(wrapped[start:end]), fontsize=size, family="monospace", va="top")
        doc.save(fig)


def _paginate(lines: list[str], per_page: int) -> list[tuple[int, int]]:
    """(start, end) of each page: at most ``per_page`` lines, and an indented line (a key's comment
    block, a wrapped line) kept with the line above it: the break goes before the block, unless
    the block is longer than half a page."""
    pages, start = [], 0
    while start < len(lines) or not pages:
        end = min(start + per_page, len(lines))
        back = end
        while back < len(lines) and lines[back][:1] == " " and back > start + per_page // 2:
            back -= 1
        if back < end and lines[back][:1] != " ":
            end = back
        pages.append((start, end))
        start = end if end > start else start + 1
    return pages


def para(fig, x: float, y: float, text: str, size: float = 8.0, width: int = 120):
    """A paragraph wrapped to the page width (matplotlib's wrap=True does not wrap in PDFs)."""
    fig.text(x, y, textwrap.fill(text, width, break_on_hyphens=False), fontsize=size, va="top")


def table(ax, header: list[str], rows: list[list], title: str | None = None, size: float = 7.0, widths=None,
           row_scale: float = 1.25, title_size: float | None = None):
    """A table of text cells (numbers as 4 significant digits) in ``ax``, header rows with a line
    break twice as tall; ``row_scale`` stretches the rows, ``title_size`` None: the axes' title size."""
    ax.axis("off")
    cells = [[v if isinstance(v, str) else f"{v:.4g}" for v in r] for r in rows]
    t = ax.table(cellText=cells, colLabels=header, loc="upper center", cellLoc="center", colWidths=widths)
    t.auto_set_font_size(False)
    t.set_fontsize(size)
    t.scale(1, row_scale)
    if any("\n" in h for h in header):
        for k in range(len(header)):
            t[0, k].set_height(2 * t[0, k].get_height())
    if title:
        ax.set_title(title, loc="left", **({} if title_size is None else {"fontsize": title_size}))
    return t


def mark_rows(t, rows: list[int], ncols: int, color: str = "#f6c6c6") -> None:
    """Rows ``rows`` (0 = the first data row) of a :func:`table` on a coloured background, in bold."""
    for k in rows:
        for j in range(ncols):
            cell = t[k + 1, j]
            cell.set_facecolor(color)
            cell.get_text().set_weight("bold")


def pad(ax, x, y, share: float = 0.04) -> None:
    """Limits a little beyond the data, so that the outer rows of points stay off the spines."""
    for lim, v in ((ax.set_xlim, np.asarray(x)), (ax.set_ylim, np.asarray(y))):
        span = v.max() - v.min()
        lim(v.min() - share * span, v.max() + share * span)


def xy_labels(ax) -> None:
    ax.set_xlabel("X2 (1/s^2)")
    ax.set_ylabel("X3 (1/(kg m^2))")


def pid_text() -> str:
    return " / ".join(f"{g:g}" for g in PAPER_FIXED_PID)


def plain_log_ticks(ax, which: str = "y", subs=(1.0,)) -> None:
    """Log-scale tick labels as plain numbers (0.1, 1, 10), not 10 with a superscript: the
    superscript is drawn at 70 % of the tick size, below the pages' smallest font. ``subs``: the
    ticks in each decade (1, 2, 5: three per decade, for a short range)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis in ([ax.xaxis] if which in ("x", "both") else []) + ([ax.yaxis] if which in ("y", "both") else []):
        axis.set_major_locator(LogLocator(subs=subs))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())


MIN_FONT_PT = 7.0
"""The smallest font a review page uses (pt)."""


def table_bottom(fig, t) -> float:
    """The lower edge of table ``t`` (from :func:`table`) in figure coordinates, as drawn: where the text
    under a table of any length goes."""
    box = t.get_window_extent(fig.canvas.get_renderer())
    return float(fig.transFigure.inverted().transform((0.0, box.y0))[1])
