"""Checks of what a user asks for, shared by the command line and Blender: frame ranges, method names.

Each check raises ``ValueError`` with the message to show; callers wrap it
in their own error (argparse, :class:`blender.render.RenderError`, an
operator report).  N has its rule in :func:`interp.keyframes.check_n_skip`.
"""

from __future__ import annotations

#: Significant digits a writer accepts: 0 (exact: the shortest text that reads back) or 1-17.
MAX_DIGITS = 17


def parse_frame_range(text: str) -> tuple[int, int]:
    """``"600-800"`` (or ``"600:800"``) → ``(600, 800)``: whole numbers, first <= last."""
    try:
        a, b = (int(v) for v in str(text).strip().replace(":", "-").split("-", 1))
    except ValueError:
        raise ValueError(f"bad frame range {text!r}; expected FIRST-LAST, e.g. 600-800") from None
    if b < a:
        raise ValueError(f"empty frame range {text!r}; expected FIRST-LAST with FIRST <= LAST")
    return a, b


def check_frame_range(frames, first: int, last: int, *, what: str = "the clip") -> tuple[int, int]:
    """``frames`` ``(a, b)`` if inside ``first..last`` (the frames of ``what``), else ``ValueError``."""
    a, b = int(frames[0]), int(frames[1])
    if b < a:
        raise ValueError(f"empty frame range {a}-{b}")
    if a < first or b > last:
        raise ValueError(f"frame range {a}-{b} is outside {what} (frames {first}-{last})")
    return a, b


def check_digits(digits) -> int:
    """Significant digits: 0 (exact) or 1..:data:`MAX_DIGITS`, else ``ValueError``."""
    d = int(digits)
    if not 0 <= d <= MAX_DIGITS:
        raise ValueError(f"--digits must be 0 (exact) or 1-{MAX_DIGITS}, not {d}")
    return d


def method_ids(values, known, *, allow_all: bool = True) -> list[str]:
    """Method names (any case, comma or space separated; ``all``) → the ``known`` ids they name, in order.

    ``known``: the valid ids as the caller spells them (e.g. lower case);
    an unknown name raises ``ValueError`` naming the choices.
    """
    known = list(known)
    by_key = {k.lower(): k for k in known}
    names = [n.strip() for v in (values or []) for n in str(v).split(",") if n.strip()]
    if allow_all and (not names or [n.lower() for n in names] == ["all"]):
        return known
    out = []
    for name in names:
        if name.lower() not in by_key:
            choices = ", ".join((["all"] if allow_all else []) + [k.lower() for k in known])
            raise ValueError(f"unknown method {name!r}; choose from: {choices}")
        out.append(by_key[name.lower()])
    if not out:
        raise ValueError("no method given")
    return out
