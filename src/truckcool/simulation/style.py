"""How results look, for the PNG figures and the HTML report alike.

Owns the readable controller names, colours and line styles (:data:`CONTROLLER_STYLE`), the
choice of the time unit from a run's length (:func:`time_scale`) and the labelled guide lines
of T_cl1: each controller's own reference or switch points (:func:`t_cl1_guides`) and the
60 degC limit. Line styles differ per controller so overlaid lines that coincide (PI under
NMPC while both hold 48 degC) stay visible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from truckcool.simulation.result import COMPONENT_LIMITS_C

DEG_C = "\N{DEGREE SIGN}C"
"""The unit of temperatures in figures and reports."""

T_CL1_LIMIT_C = COMPONENT_LIMITS_C["t_cl1"]
"""T_cl1 max <= 60 degC (SPEC 7), drawn as a labelled limit."""


@dataclass(frozen=True)
class LineStyle:
    """Name, colour and line style of one controller, in matplotlib's and plotly's terms."""

    name: str
    color: str
    mpl_dash: str
    plotly_dash: str
    width: float
    zorder: int


_STYLES = {
    "nmpc": LineStyle("NMPC", "#1f77b4", "-", "solid", 2.4, 2),
    "pi": LineStyle("PI (paper)", "#ff7f0e", "--", "dash", 1.8, 3),
    "pi-tuned": LineStyle("PI (tuned)", "#9467bd", ":", "dot", 2.0, 3),
    "rb": LineStyle("RB", "#2ca02c", "-.", "dashdot", 1.6, 3),
    "optimum": LineStyle("Optimum", "#000000", ":", "dot", 1.4, 4),
}

CONTROLLER_STYLE = {k: (s.name, s.color) for k, s in _STYLES.items()}
"""Controller code name -> (readable name, colour)."""

_VARIANT_DASHES = (("-", "solid"), ("--", "dash"), (":", "dot"), ("-.", "dashdot"),
                   ((0, (5, 1, 1, 1, 1, 1)), "longdashdot"), ((0, (8, 3)), "longdash"))
_VARIANT_COLORS = ("#1f77b4", "#d62728", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")


def controller_style(controller: str) -> LineStyle:
    """The :class:`LineStyle` of a controller (a neutral one for unknown names).

    Parameters
    ----------
    controller : str
        A controller kind (``rb``, ``pi``, ``pi-tuned``, ``nmpc``).

    Returns
    -------
    LineStyle
        Colour, dash and display name.
    """
    return _STYLES.get(controller, LineStyle(controller, "#7f7f7f", "-", "solid", 1.5, 3))


def line_styles(keys: Sequence[tuple[str, str]]) -> dict[tuple[str, str], LineStyle]:
    """Styles for ``(controller, label)`` lines drawn together.

    Distinct controllers keep their own style; several lines of one controller (the NMPC
    variants of a horizon or weight study) get distinct colours and dash patterns, named
    ``NMPC <label>``.

    Parameters
    ----------
    keys : sequence of (str, str)
        ``(controller, label)`` of each line.

    Returns
    -------
    dict
        ``{(controller, label): LineStyle}``.
    """
    per_ctrl: dict[str, list[tuple[str, str]]] = {}
    for key in keys:
        per_ctrl.setdefault(key[0], []).append(key)
    out = {}
    for ctrl, group in per_ctrl.items():
        base = controller_style(ctrl)
        if len(group) == 1:
            out[group[0]] = base
            continue
        for i, key in enumerate(group):
            mpl, ply = _VARIANT_DASHES[i % len(_VARIANT_DASHES)]
            out[key] = LineStyle(f"{base.name} {key[1]}".strip(),
                                 _VARIANT_COLORS[i % len(_VARIANT_COLORS)], mpl, ply,
                                 max(1.2, base.width - 0.2 * i), base.zorder + i)
    return out


def time_scale(duration_s: float) -> tuple[float, str]:
    """(seconds per unit, unit) of a time axis for a run of ``duration_s``: s, min or h.

    Up to 15 min in seconds, up to 3 h in minutes, longer runs in hours.

    Parameters
    ----------
    duration_s : float
        Length of the run, s.

    Returns
    -------
    tuple
        (seconds per unit, unit name).
    """
    if duration_s <= 900.0:
        return 1.0, "s"
    if duration_s <= 3 * 3600.0:
        return 60.0, "min"
    return 3600.0, "h"


@dataclass(frozen=True)
class Guide:
    """A horizontal line of a T_cl1 plot: value and label."""

    value_c: float
    label: str
    kind: str  # "reference", "switch" or "limit"


def _own_guides(controller: str, config) -> list[tuple[float, str, str]]:
    if controller == "rb":
        rb = config.rule_based
        return [(rb.fan_on_c, "fan on", "switch"), (rb.fan_off_c, "fan off", "switch")]
    ref = {"nmpc": lambda: config.nmpc.t_ref_c, "pi": lambda: config.pi.t_ref_c,
           "pi-tuned": lambda: config.pi_tuned.t_ref_c}.get(controller)
    return [] if ref is None else [(ref(), "reference", "reference")]


def t_cl1_guides(controllers: Sequence[str], config=None) -> list[Guide]:
    """Labelled guide lines of T_cl1 for the ``controllers`` drawn together, then the limit.

    NMPC and the PIs track a reference (``t_ref_c`` of their table), the rule-based controller
    does not: it switches its fan on and off at ``fan_on_c`` / ``fan_off_c``
    (``[rule_based]``). Equal lines of several controllers are drawn once, labelled with all
    their names; the labels name the controller only when more than one is drawn.

    Parameters
    ----------
    controllers : sequence of str
        Controller kinds drawn together.
    config : RunConfig, optional
        The run configuration whose settings the guides show (default: the defaults).

    Returns
    -------
    list of Guide
        The guides, the 60 degC limit last.
    """
    from truckcool.simulation.config import RunConfig

    config = config or RunConfig()
    merged: dict[tuple[float, str, str], list[str]] = {}
    for ctrl in dict.fromkeys(controllers):
        for value, what, kind in _own_guides(ctrl, config):
            merged.setdefault((float(value), what, kind), []).append(controller_style(ctrl).name)
    many = len(dict.fromkeys(controllers)) > 1
    out = []
    for (value, what, kind), names in merged.items():
        prefix = "RB " if kind == "switch" and many else ""
        who = f" ({', '.join(names)})" if many and kind == "reference" else ""
        out.append(Guide(value, f"{prefix}{what} {value:g} {DEG_C}{who}", kind))
    out.append(Guide(T_CL1_LIMIT_C, f"limit {T_CL1_LIMIT_C:g} {DEG_C}", "limit"))
    return out


GUIDE_MPL = {"reference": dict(color="k", ls="--", lw=0.9),
             "switch": dict(color="tab:green", ls=":", lw=1.0),
             "limit": dict(color="tab:red", ls="-", lw=0.9, alpha=0.8)}
"""matplotlib line properties of each guide kind."""

GUIDE_PLOTLY = {"reference": dict(color="black", dash="dash", width=1),
                "switch": dict(color="#2ca02c", dash="dot", width=1.2),
                "limit": dict(color="#d62728", dash="solid", width=1)}
"""plotly line properties of each guide kind."""


def draw_guides_mpl(ax, guides: Sequence[Guide]) -> None:
    """Draw labelled guides on a matplotlib axis.

    Labels sit at the left end, where a warm-up starts well below them, on a translucent
    background (the limit's below its line, inside the axes).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axis.
    guides : sequence of Guide
        Horizontal lines with their labels.
    """
    for g in guides:
        ax.axhline(g.value_c, **GUIDE_MPL[g.kind], zorder=1)
        below = g.kind == "limit"
        ax.annotate(g.label, xy=(0.0, g.value_c), xycoords=("axes fraction", "data"),
                    xytext=(4, -2 if below else 2), textcoords="offset points", ha="left",
                    va="top" if below else "bottom", fontsize=7,
                    color=GUIDE_MPL[g.kind]["color"], zorder=5,
                    bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.75))


HEAT_LOAD_LABEL = "heat load 2 Q_loss_M + Q_loss_aux"


def heat_load_w(q_loss_m_w, q_loss_aux_w):
    """Heat the drivetrain puts into the MT circuit, W: both motors' losses and the auxiliary
    (inverters, fuel-cell auxiliaries) losses, as the circuit model takes them.

    Parameters
    ----------
    q_loss_m_w : float or array_like
        Loss of one motor, W (the circuit holds two).
    q_loss_aux_w : float or array_like
        Auxiliary losses, W.

    Returns
    -------
    float or numpy.ndarray
        Heat load, W.
    """
    return 2.0 * q_loss_m_w + q_loss_aux_w
