"""One look for every footplace figure: a fixed style per controller, type sizes, resolution.

Both figure modules (:mod:`footplace.plots.figures` for the paper's Figs. 3-7
and ``simulate --plot``, :mod:`footplace.benchmark.figures` for the sweep
plots and the heat map) draw a controller with :func:`controller_style`, so
``lip`` looks the same everywhere. Colours are the Okabe-Ito palette
(distinguishable with the common colour-vision deficiencies); as it has
eight colours, every built-in controller also has its own marker, and those
sharing a colour differ in line style too. A controller from a plug-in gets
a style derived from its name (stable from run to run), drawn with the
dash-dot line that no built-in uses.
"""

from __future__ import annotations

import zlib
from contextlib import contextmanager
from typing import NamedTuple

import matplotlib

__all__ = [
    "DPI",
    "FORMATS",
    "OKABE_ITO",
    "ControllerStyle",
    "controller_label",
    "controller_style",
    "figure_context",
]

FORMATS = ("png", "svg", "pdf")
"""File formats the figure writers accept (``--format``)."""

DPI = 120
"""Resolution of raster figures [dots per inch]."""

OKABE_ITO = {
    "vermillion": "#D55E00",
    "blue": "#0072B2",
    "orange": "#E69F00",
    "bluish_green": "#009E73",
    "reddish_purple": "#CC79A7",
    "sky_blue": "#56B4E9",
    "black": "#000000",
    "yellow": "#F0E442",  # too pale for lines on white; used only as a last resort
}
"""Okabe & Ito's colour-blind-safe palette (hex)."""


class ControllerStyle(NamedTuple):
    """How one controller is drawn (matplotlib ``color``, ``marker``, ``linestyle``)."""

    color: str
    marker: str
    linestyle: str

    def line(self) -> dict:
        """Keyword arguments for ``Axes.plot``."""
        return {"color": self.color, "marker": self.marker, "linestyle": self.linestyle}


_C = OKABE_ITO
_BUILTIN = {
    "lip": ControllerStyle(_C["vermillion"], "o", "-"),
    "online": ControllerStyle(_C["blue"], "s", "-"),
    "raibert": ControllerStyle(_C["bluish_green"], "^", "-"),
    "you": ControllerStyle(_C["reddish_purple"], "v", "-"),
    "you_alpha": ControllerStyle(_C["reddish_purple"], "<", "--"),
    "capture_point": ControllerStyle(_C["black"], "D", "-"),
    "hlip": ControllerStyle(_C["orange"], "P", "--"),  # hlip ≡ lip on the flat LIP: dashed over solid
    "lip_integral": ControllerStyle(_C["vermillion"], "X", ":"),
    "online_rls": ControllerStyle(_C["sky_blue"], "h", "-"),
    "online_lag": ControllerStyle(_C["bluish_green"], ">", "--"),
    "online_robust": ControllerStyle(_C["blue"], "*", ":"),  # ≈ online_lag: dotted, another marker
    "alip": ControllerStyle(_C["orange"], "p", "-"),
    "adaptive": ControllerStyle(_C["black"], "8", "--"),
}
_PLUGIN_COLORS = [c for name, c in _C.items() if name != "yellow"]
_PLUGIN_MARKERS = ("p", "d", "H", "8", "1", "2", "3", "4")

_LABELS = {"lip": "LIP model", "online": "online estimation"}


def controller_style(name: str) -> ControllerStyle:
    """The style of controller ``name``: fixed for the built-in ones, derived from the name otherwise."""
    try:
        return _BUILTIN[name]
    except KeyError:
        h = zlib.crc32(name.encode())
        return ControllerStyle(
            _PLUGIN_COLORS[h % len(_PLUGIN_COLORS)],
            _PLUGIN_MARKERS[(h // len(_PLUGIN_COLORS)) % len(_PLUGIN_MARKERS)],
            "-.",
        )


def controller_label(name: str) -> str:
    """The reader's label: "LIP model" for ``lip``, "online estimation" for ``online``, else ``name``."""
    return _LABELS.get(name, name)


_RC = {
    "font.size": 11,
    "axes.titlesize": 11,
    "axes.labelsize": 11,
    "legend.fontsize": 10,
    "xtick.labelsize": 10,
    "ytick.labelsize": 10,
    "figure.titlesize": 13,
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.5,
    "legend.framealpha": 0.9,
    "savefig.dpi": DPI,
}


@contextmanager
def figure_context():
    """Type sizes and grid for figures built inside (text takes its size when it is created)."""
    with matplotlib.rc_context(_RC):
        yield
