"""The colours every figure of the report, the study and the run pages shares, and their label wrapping."""

from __future__ import annotations

#: Okabe & Ito's colour-blind-safe palette (Color Universal Design), in their order.
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7", "#000000")
#: Per-frame tracking states, one colour each from :data:`OKABE_ITO` (grey for "not yet"), the same on every
#: figure and page: ok bluish green, recently_lost orange, lost vermillion.
STATE_COLOURS = {"ok": "#009E73", "recently_lost": "#E69F00", "lost": "#D55E00", "not_initialised": "#999999",
                 "not_processed": "#000000"}
#: A tracked frame whose aligned position is off the path (not correct): reddish purple.
INCORRECT_COLOUR = "#CC79A7"
#: Arm colours of the multi-run figures: Okabe-Ito from blue on.
ARM_COLOURS = ("#0072B2", "#E69F00", "#56B4E9", "#009E73", "#D55E00", "#CC79A7", "#F0E442", "#000000")
STATE_ORDER = ("not_initialised", "ok", "recently_lost", "lost", "not_processed")


def wrap_label(label: str) -> str:
    return label.replace("/", "/\n")
