"""The argument checks the command line and Blender share (keyframes.check_n_skip, arguments)."""

import pytest

from mocap_interp import arguments
from mocap_interp.interp import keyframes


def test_check_n_skip():
    assert keyframes.check_n_skip(0, 2) == 0
    assert keyframes.check_n_skip(139, 141) == 139
    for n, frames, message in [
        (-1, 141, ">= 0"),
        (140, 141, "larger than the clip: 141 frames allow N <= 139"),
        (5, 1, "at least 2"),
        (2.5, 100, "whole number"),
        ("x", 100, "whole number"),
    ]:
        with pytest.raises(ValueError, match=message):
            keyframes.check_n_skip(n, frames)
    with pytest.raises(ValueError, match="larger than the range"):
        keyframes.check_n_skip(10, 5, what="the range")


def test_frame_ranges():
    assert arguments.parse_frame_range("600-800") == (600, 800)
    assert arguments.parse_frame_range(" 5:9 ") == (5, 9)
    for text, message in [("abc", "bad frame range"), ("9-5", "empty"), ("1-2-3", "bad"), ("", "bad")]:
        with pytest.raises(ValueError, match=message):
            arguments.parse_frame_range(text)
    assert arguments.check_frame_range((1, 141), 1, 141) == (1, 141)
    for frames in [(0, 10), (100, 142), (5000, 6000)]:
        with pytest.raises(ValueError, match=r"outside x\.amc \(frames 1-141\)"):
            arguments.check_frame_range(frames, 1, 141, what="x.amc")


def test_digits_and_methods():
    assert [arguments.check_digits(d) for d in (0, 1, 17)] == [0, 1, 17]
    for d in (-1, 18, 100):
        with pytest.raises(ValueError, match="digits"):
            arguments.check_digits(d)
    known = ["slerp", "squad", "cubic_quat"]
    assert arguments.method_ids(["all"], known) == known
    assert arguments.method_ids([], known) == known
    assert arguments.method_ids(["SLERP,squad", "cubic_quat"], known) == known
    with pytest.raises(ValueError, match="unknown method 'nope'; choose from: all, slerp"):
        arguments.method_ids(["slerp", "nope"], known)
    with pytest.raises(ValueError, match="unknown method 'all'"):
        arguments.method_ids(["all"], known, allow_all=False)
