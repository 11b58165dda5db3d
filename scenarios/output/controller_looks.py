"""How each controller is drawn in every figure: its legend label, colour and line style.

One table (PAPER_CONTROLLER_LOOKS) gives the paper's controllers A-D a label and a colour; an
offset-free variant (registry.OFFSET_FREE_CONTROLLER_NAMES) is drawn in its paper controller's
hue, darker, and dashed, so the two read as related and both stay visible where they overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

from quadcosim.registry import ALL_CONTROLLER_NAMES, OFFSET_FREE_SUFFIX

PAPER_CONTROLLER_LOOKS = {
    "pid": ("(A) PID", "#1f77b4"),
    "mpc": ("(B) MPC", "#ff7f0e"),
    "cascade": ("(C) cascade PID-MPC", "#2ca02c"),
    "parallel": ("(D) parallel PID-MPC", "#d62728"),
}
"""The one table of how each paper controller is drawn: its label and colour (matplotlib's
tab:blue, tab:orange, tab:green, tab:red). Every other controller's look is derived from it."""
OFFSET_FREE_SHADE = 0.6
"""An offset-free variant's colour: its paper controller's with each RGB channel times this
(the same hue, darker), drawn dashed so that both stay visible where they overlap."""
PAPER_LINESTYLE, OFFSET_FREE_LINESTYLE = "-", "--"


@dataclass(frozen=True)
class ControllerLook:
    """How a controller's lines are drawn: legend label, colour (#rrggbb) and line style."""

    label: str
    color: str
    linestyle: str


def _darker(color: str, factor: float) -> str:
    """#rrggbb with each channel times factor (0..1): the same hue, darker."""
    channels = (int(color[i : i + 2], 16) for i in (1, 3, 5))
    return "#" + "".join(f"{round(c * factor):02x}" for c in channels)


def _look(controller: str) -> ControllerLook:
    if controller in PAPER_CONTROLLER_LOOKS:
        label, color = PAPER_CONTROLLER_LOOKS[controller]
        return ControllerLook(label, color, PAPER_LINESTYLE)
    paper = controller.removesuffix(OFFSET_FREE_SUFFIX)
    label, color = PAPER_CONTROLLER_LOOKS[paper]
    return ControllerLook(
        f"{label}, offset-free", _darker(color, OFFSET_FREE_SHADE), OFFSET_FREE_LINESTYLE
    )


CONTROLLER_LOOKS = {name: _look(name) for name in ALL_CONTROLLER_NAMES}
"""Every controller of registry.ALL_CONTROLLER_NAMES -> its look, each colour distinct."""
CONTROLLER_LABELS = {name: label for name, (label, _) in PAPER_CONTROLLER_LOOKS.items()}
CONTROLLER_COLORS = {name: look.color for name, look in CONTROLLER_LOOKS.items()}


def line_keywords(controller: str) -> dict[str, str]:
    """matplotlib line keywords (label, color, linestyle) of a controller; an unknown name is
    labelled with itself and coloured by matplotlib's cycle."""
    look = CONTROLLER_LOOKS.get(controller)
    if look is None:
        return {"label": controller}
    return {"label": look.label, "color": look.color, "linestyle": look.linestyle}
