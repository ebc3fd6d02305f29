"""mocap_interp command line.

    python cli.py interpolate ASF AMC --method bezier_slerp -N 40 -o out.amc [--mocapplayer]
        [--force-3dof | --project-dofs]
    python cli.py evaluate ASF AMC [ASF AMC ...] --methods all -N 5 10 20 40 [--csv FILE]
        [--blender-baseline] [--gaps-bench 5 10 20 40 80 [--gap-trials 100] [--gap-seed 0]]
    python cli.py render --asf A.asf --amc M.amc -N 40 --methods bezier_slerp [slerp ...]
        --layout superimposed|side --out video.mp4 [--frames 600-800] [--resolution 1280x720]
        [--every 4] [--png DIR]
    python cli.py report ASF AMC [ASF AMC ...] -N 20 [--methods ...] [--ns 5 10 20 40 60]
        [--joint lfemur --axis x --frames 600-800] [--root-axis z --root-frames 200-500]
        [--gaps-bench 5 10 20 40 80 [--gap-trials 20] [--gap-seed 0]] [--no-blender-baseline] --out report/
    python cli.py reduce ASF AMC (--ratio 0.048 | --count K | --tolerance-cm 0.5 [--tolerance-kind max|mean]
        | --tolerance-deg D) [--mode poses|curves] [--handles aligned|free] -o out.amc [--keys-out keys.json]
    python cli.py study DIR_OR_GLOB [...] --methods all -N 5 10 20 40 [--reduce 0.025 0.048 0.091]
        [--gaps-bench [5 10 20 40 80] [--gap-trials 20] [--gap-seed 0]]
        --out results/ [--workers K] [--scheduler local|tcp://HOST:PORT] [--asf A.asf] [--index FILE]
    python cli.py fill ASF AMC (--gaps BONE:FROM-TO[,...] | --glitches) [--method M|auto] -o out.amc
    blender -b --python cli.py -- SUBCOMMAND ...   (arguments after "--")

The source tree is loaded as the package ``mocap_interp`` (no install
needed).  A subcommand is a ``run_*(args) -> int`` function plus an
``add_*(subparsers)`` registration listed in :data:`SUBCOMMANDS`; Blender
subcommands import ``bpy`` inside their function, never at module level.
What every subcommand gets from :func:`main`: a bad argument raised as
:class:`UsageError` (or ``ValueError``, a format error, a refused output)
exits 2 with ``cli.py CMD: error: …`` on one line, an ``OSError`` exits 1;
SIGINT / SIGTERM / SIGHUP raise (``KeyboardInterrupt`` / :class:`Terminated`)
so that ``finally`` blocks run, and exit 128 + the signal; warnings are one
line each, five at most.  Its outputs are checked before the work with
:func:`_outputs` and written with :func:`io_asf_amc.files.atomic_write`
(or ``atomic_path`` for a writer that needs a file name); every option has
help text (the default is added to it), and :data:`EXAMPLES` holds its
``--help`` example lines.
"""

from __future__ import annotations

import _signal  # the C module: ready at once (``signal`` imports enum first)
import os
import sys

#: The signals that end a run: each exits 128 + its number, outputs left as they were.
STOP_NAMES = {getattr(_signal, n): n for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(_signal, n)}
STOP_SIGNALS = tuple(STOP_NAMES)


def _stop_while_starting(signum, frame):
    """A signal while Python imports and parses (before any output is open): one line, no traceback."""
    os.write(2, f"cli.py: interrupted ({STOP_NAMES.get(signum, signum)}) while starting\n".encode())
    os._exit(128 + signum)


def _handle(signals, handler) -> None:
    """``handler`` for each of ``signals`` not ignored by the caller (``nohup``, a background job)."""
    for s in signals:
        if _signal.getsignal(s) is not _signal.SIG_IGN:
            _signal.signal(s, handler)


if __name__ == "__main__":  # first of all: Ctrl-C during the imports below gives no traceback
    _handle(STOP_SIGNALS, _stop_while_starting)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import importlib.util  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent

# OpenBLAS starts a thread pool when numpy is imported, a cost at every start for nothing: no
# subcommand does a large matrix product (numpy's elementwise work is single-threaded anyway).
# One thread, unless the user chose a number.
if not {"OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS"} & os.environ.keys():
    os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _keep_freed_memory() -> None:
    """glibc's malloc keeps freed blocks for the next array (:func:`parallel.heap.keep_freed_memory`)."""
    from mocap_interp.parallel.heap import keep_freed_memory

    keep_freed_memory()


sys.path.insert(0, str(ROOT / "tools"))
try:
    from source_package import load_source_package
finally:
    sys.path.pop(0)
load_source_package()


# --- helpers ---------------------------------------------------------------------------


KEEP_LAST = "make the last frame a key"
NO_PROGRESS = "no progress bar on stderr"

#: Two or three example lines per subcommand, at the end of its --help.
EXAMPLES = {
    "interpolate": [
        "cli.py interpolate 07-walk.asf 07_05-walk.amc -m slerp -N 20 -o walk_slerp.amc",
        "cli.py interpolate 07-walk.asf 07_05-walk.amc -m bezier_euler -N 40 --mocapplayer -o walk.amc",
    ],
    "evaluate": [
        "cli.py evaluate 07-walk.asf 07_05-walk.amc --methods all -N 5 10 20 40",
        "cli.py evaluate 07-walk.asf 07_05-walk.amc 09-run.asf 09_06-run.amc --methods slerp squad --csv e",
    ],
    "render": [
        "cli.py render --asf 07-walk.asf --amc 07_05-walk.amc --methods slerp bezier_slerp --out walk.mp4",
        "cli.py render --asf 07-walk.asf --amc 07_05-walk.amc --layout side --frames 100-300 --png frames/",
    ],
    "report": [
        "cli.py report 07-walk.asf 07_05-walk.amc -N 20 --out report/",
        "cli.py report 135-martialArts.asf 135_06-martialArts.amc --frames 600-800 --reduce 0.025 0.048",
    ],
    "reduce": [
        "cli.py reduce 07-walk.asf 07_05-walk.amc --ratio 0.048 -o walk_reduced.amc",
        "cli.py reduce 07-walk.asf 07_05-walk.amc --tolerance-cm 0.5 --mode curves -o w.amc --keys-out k",
    ],
    "study": [
        "cli.py study cmu/subjects --methods all -N 5 10 20 40 --out results/",
        "cli.py study 'mocap/*.amc' --reduce 0.025 0.048 --workers 2 --out results/",
        "cli.py study 'mocap/*.amc' --gaps-bench 10 40 --gap-trials 10 --out results/",
    ],
}


class _Help(argparse.RawDescriptionHelpFormatter):
    """Help text with every option's default (unless the text gives it), the examples as written."""

    def _get_help_string(self, action) -> str:
        text = action.help or ""
        if not action.option_strings or "default" in text or action.default is argparse.SUPPRESS:
            return text
        if action.required:
            return f"{text} (required)"
        default = action.default
        if isinstance(action, argparse.BooleanOptionalAction):
            shown = "yes" if default else "no" if default is not None else "automatic"
        elif isinstance(action, argparse._StoreTrueAction | argparse._StoreFalseAction):
            shown = "off"
        elif default is None:
            shown = "none"
        elif isinstance(default, list | tuple):
            shown = " ".join(map(str, default)) or "none"
        else:
            shown = str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


def _with_examples(command: str, parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = _Help
    if command in EXAMPLES:
        parser.epilog = "examples:\n" + "\n".join(f"  {line}" for line in EXAMPLES[command])


class UsageError(Exception):
    """A bad argument or argument combination: one line on stderr, exit status 2."""


EXIT_USAGE, EXIT_IO = 2, 1


def method_names() -> list[str]:
    from mocap_interp.interp.methods import METHODS

    return [m.lower() for m in METHODS]


def _methods_arg(values: list[str]) -> list[str]:
    from mocap_interp.arguments import method_ids

    try:
        return method_ids(values, method_names())
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _frame_range(text: str) -> tuple[int, int]:
    """argparse type of ``--frames``-like options (:func:`arguments.parse_frame_range`)."""
    from mocap_interp.arguments import parse_frame_range

    try:
        return parse_frame_range(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _digits(text: str) -> int:
    from mocap_interp.arguments import check_digits

    try:
        return check_digits(int(text))
    except ValueError as exc:
        message = str(exc) if "digits" in str(exc) else f"not a whole number: {text!r}"
        raise argparse.ArgumentTypeError(message) from None


def _check_n(n: int, channels, what: str) -> int:
    from mocap_interp.interp.keyframes import check_n_skip

    try:
        return check_n_skip(n, channels.n_frames)
    except ValueError as exc:
        raise UsageError(f"{what}: {exc}") from None


def _check_budgets(budgets) -> None:
    """``--reduce`` budgets: fractions of keyframe points kept, in (0, 1)."""
    for b in budgets:
        if not 0.0 < b < 1.0:
            raise UsageError(f"--reduce {b:g}: expected a fraction of keys kept in (0, 1), e.g. 0.048")


def _check_frames(frames, channels, what: str):
    """``frames`` (AMC frames from 1) inside the clip ``what``, or a :class:`UsageError`; None passes."""
    from mocap_interp.arguments import check_frame_range

    if frames is None:
        return None
    try:
        return check_frame_range(frames, 1, channels.n_frames, what=what)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _output(path: str, inputs) -> str:
    """An output path checked before the work (:func:`io_asf_amc.files.check_output`)."""
    _outputs([path], inputs)
    return path


def _outputs(paths, inputs) -> None:
    """Every output (None skipped) a regular file or new, in a writable folder, none an input, no two
    the same file (:func:`io_asf_amc.files.check_outputs`): refused before any work."""
    from mocap_interp.io_asf_amc.files import check_outputs

    check_outputs(paths, inputs)


def _load_clip(asf_path: str, amc_path: str):
    from mocap_interp.interp.channels import Channels
    from mocap_interp.io_asf_amc.amc import read_amc
    from mocap_interp.io_asf_amc.asf import read_asf

    skeleton = read_asf(asf_path)
    motion = read_amc(amc_path, skeleton)
    return skeleton, motion, Channels.from_motion(skeleton, motion)


def _bpy_available() -> bool:
    return "bpy" in sys.modules or importlib.util.find_spec("bpy") is not None


def _open_blender():
    """``bpy`` on an empty factory scene; outside Blender the user folder is a temp dir (no user config)."""
    if "bpy" not in sys.modules:
        import tempfile

        os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="mocap_interp_cli_"))
    import bpy

    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    return bpy


def blender_baseline_factory():
    """``(asf, amc) -> BlenderClip`` (Blender's own F-curves, the ``blender_fcurve`` row); starts bpy."""
    _open_blender()
    from mocap_interp.blender.baseline import BlenderClip

    return BlenderClip


def Progress(total: int, *, enabled: bool = True):
    """The console progress bar of the subcommands (:class:`console.ProgressBar`)."""
    from mocap_interp.console import ProgressBar

    return ProgressBar(total, enabled=enabled)


# --- interpolate -----------------------------------------------------------------------


def add_interpolate(sub) -> None:
    p = sub.add_parser("interpolate", help="drop N frames between keys, refill them, write an AMC")
    p.add_argument("asf", help="the skeleton (.asf)")
    p.add_argument("amc", help="the motion (.amc)")
    p.add_argument(
        "--method", "-m", default="bezier_slerp", type=str.lower, choices=method_names(),
        help="the interpolator that refills the dropped frames",
    )  # fmt: skip
    p.add_argument("-N", "--n-skip", dest="n_skip", type=int, default=40, help="frames dropped between keys")
    p.add_argument("-o", "--output", required=True, help="the refilled motion (.amc)")
    p.add_argument(
        "--mocapplayer",
        action="store_true",
        help="mocapPlayer-compatible: tail after the last key copied, :FORCE-ALL-JOINTS-BE-3DOF output, "
        "values with 6 significant digits like mocapPlayer's %%g",
    )
    p.add_argument(
        "--digits",
        type=_digits,
        default=None,
        help="significant digits of the written values (default 10, 6 with --mocapplayer; 0: the shortest "
        "text that reads back bit for bit). Keys are always exact copies of the input: if they need more "
        "digits, every value is written exactly",
    )
    p.add_argument(
        "--keep-last",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="make the last frame a key (default: yes, except with --mocapplayer)",
    )
    layout = p.add_mutually_exclusive_group()
    layout.add_argument(
        "--force-3dof",
        action="store_true",
        help="write all of rx ry rz on every bone (:FORCE-ALL-JOINTS-BE-3DOF; implied by --mocapplayer). "
        "This is the default for a quaternion method on a skeleton with 2-dof bones: their result "
        "generally leaves the bone's two dofs, and only the 3-dof layout holds it exactly",
    )
    layout.add_argument(
        "--project-dofs",
        action="store_true",
        help="write each bone's ASF dofs only (the plain layout) even for a quaternion method: a 2-dof "
        "bone's result is projected to the nearest rotation its dofs can express (off by up to ~20° "
        "at large N); Euler methods always stay on the dofs",
    )
    p.set_defaults(func=run_interpolate)


def _leaves_dofs(skeleton, method: str, bones=None) -> list[str]:
    """The 2-dof bones (of ``bones``, default every bone) whose ``method`` result can leave their dofs:
    none for an Euler method; a quaternion method, pattern fill and ``auto`` turn a bone freely.

    (A 1-dof bone's quaternion result stays on its axis, an Euler method on every bone's dofs.)
    """
    from mocap_interp.interp.methods import METHODS
    from mocap_interp.io_asf_amc.skeleton import ROTATION_DOFS

    known = METHODS.get(method.upper())
    if known is not None and known.rotation != "quaternion":
        return []
    names = skeleton.bone_names if bones is None else bones
    return [
        n for n in names if n != "root" and sum(d.lower() in ROTATION_DOFS for d in skeleton.dofs_of(n)) == 2
    ]


def _three_dof_layout(args, skeleton, bones=None, *, forced: bool) -> bool:
    """Whether the AMC is written ``:FORCE-ALL-JOINTS-BE-3DOF``: ``forced``, or (without
    ``--project-dofs``) where ``args.method`` can turn a 2-dof bone of ``bones`` off its dofs, said once."""
    if forced or args.project_dofs:
        return bool(forced)
    leaving = _leaves_dofs(skeleton, args.method, bones)
    if leaving:
        shown = ", ".join(leaving[:4]) + (", …" if len(leaving) > 4 else "")
        _warn(
            f"{args.method} leaves the dofs of the 2-dof bones ({shown}): writing :FORCE-ALL-JOINTS-BE-3DOF "
            "so that the AMC holds the computed rotations (--project-dofs: plain layout, projected)"
        )
    return bool(leaving)


def _reads_back(values, digits: int) -> bool:
    """Whether every one of ``values`` (the values that must stay exact) reads back from ``%.{digits}g``."""
    import numpy as np

    from mocap_interp.io_asf_amc.amc import fits_digits

    fmt = f"%.{digits}g"
    values = np.asarray(values).ravel()
    for start in range(0, len(values), _CHECK_BLOCK):  # in blocks: the check's temporaries stay small
        block = values[start : start + _CHECK_BLOCK]
        if digits <= 15:  # the vectorised check is sure where it says yes (tiny values: not decided)
            block = block[~fits_digits(block, digits)]
        if not all(float(fmt % x) == x for x in block.tolist()):
            return False
    return True


_CHECK_BLOCK = 1 << 16


def run_interpolate(args) -> int:
    _keep_freed_memory()  # numpy only: a short process (not the Blender subcommands' renders)
    import numpy as np

    from mocap_interp.interp import keyframes, methods
    from mocap_interp.io_asf_amc.amc import write_amc
    from mocap_interp.io_asf_amc.files import atomic_write

    if args.mocapplayer and args.project_dofs:
        raise UsageError("--project-dofs contradicts --mocapplayer (:FORCE-ALL-JOINTS-BE-3DOF)")
    _output(args.output, (args.asf, args.amc))
    skeleton, motion, channels = _load_clip(args.asf, args.amc)
    _check_n(args.n_skip, channels, Path(args.amc).name)
    keep_last = (not args.mocapplayer) if args.keep_last is None else args.keep_last
    schedule = keyframes.uniform(channels.n_frames, args.n_skip, keep_last=keep_last)
    three = _three_dof_layout(args, skeleton, forced=args.mocapplayer or args.force_3dof)
    result = methods.interpolate(channels, schedule, args.method, full_3dof=three)
    del channels  # filled in place: the result's arrays are the source's
    out = result.to_motion(skeleton, motion, force_3dof=three)
    del result, motion  # the text is written from ``out`` alone
    # 10 digits (6 for mocapPlayer's %g) are far below any visible or float32 F-curve difference and
    # write twice as fast as the exact text; the keys must stay exact copies, or all goes out exact.
    digits = args.digits if args.digits is not None else (6 if args.mocapplayer else 10)
    precision = None  # exact: every value reads back bit for bit
    keys = ~schedule.dropped
    if 0 < digits < 17 and _reads_back(
        np.concatenate([v[keys].ravel() for v in out.channels.values()]), digits
    ):
        precision = digits
    with atomic_write(args.output) as f:  # the old file stays whole until the new one is complete
        write_amc(f, out, skeleton, force_3dof=three, precision=precision)
    return 0


# --- evaluate --------------------------------------------------------------------------


def add_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="error of each method on dropped frames (Markdown table, CSV)")
    p.add_argument("files", nargs="+", metavar="ASF AMC", help="pairs of skeleton and motion files")
    p.add_argument("--methods", nargs="+", default=["all"], help="'all' or method ids (lower case)")
    p.add_argument(
        "-N", "--n-skip", dest="n_skip", nargs="+", type=int, default=[5, 10, 20, 40],
        help="frames dropped between keys, one table group each",
    )  # fmt: skip
    p.add_argument("--keep-last", action=argparse.BooleanOptionalAction, default=True, help=KEEP_LAST)
    p.add_argument("--csv", help="also write the rows as CSV")
    p.add_argument("--frames", type=_frame_range, help="AMC frames (from 1) to evaluate on, e.g. 600-800")
    p.add_argument(
        "--blender-baseline",
        action="store_true",
        help="add the blender_fcurve row: Blender's own Bezier F-curves on the same keys (needs bpy); with "
        "--reduce also blender_decimate",
    )
    p.add_argument(
        "--reduce", nargs="+", type=float, default=[], metavar="RATIO",
        help="also key reduction at these fractions of keys kept: rows reduce_poses, reduce_curves (N: the "
        "fraction; errors over every frame)",
    )  # fmt: skip
    p.add_argument("--no-progress", dest="progress", action="store_false", help=NO_PROGRESS)
    _add_gap_bench_options(
        p, "instead of the uniform-N table: the Fill Gaps benchmark, seeded random gaps of these lengths "
        "(half whole-body, half one limb), MPJPE on the gap frames per fill method (--methods: those of "
        "fill); with --blender-baseline Blender's refill of the same frames", trials=100,
        before=(("--trials", "gap_trials", None), ("--seed", "gap_seed", None)),
    )  # fmt: skip
    p.set_defaults(func=run_evaluate)


def evaluate_rows(clips, method_ids, n_skips, **options) -> list[dict]:
    from mocap_interp.report.evaluation import evaluate_rows

    return evaluate_rows(clips, method_ids, n_skips, **options)


def markdown_table(rows: list[dict]) -> str:
    from mocap_interp.report.evaluation import markdown_table

    return markdown_table(rows)


def write_csv(path: str, rows: list[dict]) -> None:
    from mocap_interp.report.evaluation import write_csv

    write_csv(path, rows)


def _sub_clip(channels, first: int, last: int):
    """The AMC frames ``first..last`` (from 1) of ``channels``."""
    from dataclasses import replace

    return replace(channels, euler=channels.euler[first - 1 : last].copy(),
                   translation=channels.translation[first - 1 : last].copy())  # fmt: skip


def run_evaluate(args) -> int:
    _keep_freed_memory()
    bench = _gap_bench(args)
    if bench is not None:
        return run_gap_bench(args, *bench)
    if len(args.files) % 2:
        raise UsageError("give ASF AMC pairs")
    method_ids = _methods_arg(args.methods)
    pairs = list(zip(args.files[::2], args.files[1::2], strict=True))
    if args.csv:
        _output(args.csv, args.files)
    if args.blender_baseline and not _bpy_available():
        raise UsageError("--blender-baseline needs the bpy module (Blender as a Python module)")
    if args.blender_baseline and args.frames:
        raise UsageError("--frames and --blender-baseline: the baseline runs on whole clips")
    _check_budgets(args.reduce)
    clips = []
    for asf_path, amc_path in pairs:
        skeleton, _motion, channels = _load_clip(asf_path, amc_path)
        del _motion  # the channels hold its values
        frames = _check_frames(args.frames, channels, Path(amc_path).name)
        if frames is not None:
            channels = _sub_clip(channels, *frames)
        for n in args.n_skip:
            _check_n(n, channels, Path(amc_path).name)
        clips.append((Path(amc_path).stem, skeleton, channels))
    per_group = len(method_ids) + (1 if args.blender_baseline else 0)
    per_budget = 2 + (1 if args.blender_baseline else 0)
    total = len(pairs) * (len(args.n_skip) * per_group + len(args.reduce) * per_budget)
    progress = Progress(total, enabled=args.progress)
    baseline = decimate = None
    if args.blender_baseline:
        opened = {}
        BlenderClip = blender_baseline_factory()
        files = {Path(amc).stem: (asf, amc) for asf, amc in pairs}
        by_name = {name: channels for name, _skeleton, channels in clips}

        def blender_clip(name):
            if name not in opened:
                for other in opened.values():
                    other.remove()  # one clip in Blender at a time
                opened.clear()
                opened[name] = BlenderClip(*files[name])
            return opened[name]

        def baseline(name, schedule):
            return blender_clip(name).interpolate(by_name[name], schedule)

        def decimate(name, keep):
            return blender_clip(name).decimate(by_name[name], keep)

    rows = evaluate_rows(
        clips, method_ids, args.n_skip, keep_last=args.keep_last, progress=progress, baseline=baseline,
        budgets=args.reduce, decimate=decimate,
    )  # fmt: skip
    print(markdown_table(rows))
    if args.csv:
        write_csv(args.csv, rows)
    return 0


# --- render ----------------------------------------------------------------------------


def add_render(sub) -> None:
    p = sub.add_parser(
        "render", help="comparison video (MP4) and/or PNG frames of the capture and its refilled copies",
        epilog="examples:\n"
        "  cli.py render --asf 135.asf --amc 135_06.amc --methods bezier_slerp --out v.mp4\n"
        "  cli.py render --asf A.asf --amc M.amc --methods all --layout side --out all.mp4 --frames 600-900\n"
        "  cli.py render --asf A.asf --amc M.amc --reduce poses:0.048 --png frames/ --every 8",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument("--asf", required=True, help="skeleton (.asf)")
    p.add_argument("--amc", required=True, help="motion (.amc)")
    p.add_argument(
        "-N",
        "--n-skip",
        dest="n_skip",
        type=int,
        default=40,
        help="frames dropped between keys (default: 40)",
    )
    p.add_argument(
        "--methods", nargs="+", default=None, type=str.lower, choices=["all", *method_names()],
        help="interpolators to compare, or all (default: bezier_slerp; none with --reduce)",
    )  # fmt: skip
    p.add_argument(
        "--reduce", action="append", default=[], metavar="MODE:RATIO", type=_reduction,
        help="also a Reduce Keys result, e.g. poses:0.048 or curves:0.025 (repeatable; Aligned handles)",
    )  # fmt: skip
    p.add_argument(
        "--layout", default="superimposed", choices=["superimposed", "side"],
        help="figures on one another, or side by side in a grid (default: superimposed)",
    )  # fmt: skip
    p.add_argument(
        "--out", help="video file (.mp4); an existing one is replaced once the new one is complete"
    )
    p.add_argument("--png", metavar="DIR", help="also (or only) PNG frames DIR/frame_<frame>.png")
    p.add_argument(
        "--overwrite", action="store_true", help="replace PNG frames already in DIR (default: refuse)"
    )
    p.add_argument(
        "--frames", type=_frame_range, help="AMC frame range, e.g. 600-800 (default: the whole clip)"
    )
    p.add_argument("--resolution", default="1280x720", type=_resolution, help="WxH (default: 1280x720)")
    p.add_argument(
        "--every", type=int, default=0, help="render every k-th frame (default: 0 = the clip's fps / 30)"
    )
    p.add_argument(
        "--engine", default="workbench", type=str.lower, choices=["workbench", "eevee", "cycles"],
        help="render engine (default: workbench)",
    )  # fmt: skip
    p.add_argument("--no-ground", dest="ground", action="store_false", help="no ground (default: a ground)")
    p.add_argument("--no-shadows", dest="shadows", action="store_false", help="no shadows (default: soft)")
    p.add_argument(
        "--aa", default="fxaa", type=str.lower, choices=["off", "fxaa", "5", "8", "11", "16", "32"],
        help="Workbench anti-aliasing (default: fxaa; off: much faster on a CPU)",
    )  # fmt: skip
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.set_defaults(func=run_render)


def _reduction(text: str) -> tuple[str, float]:
    """argparse type of ``--reduce MODE:RATIO`` (``poses:0.048`` → ``("POSES", 0.048)``)."""
    mode, sep, ratio = text.partition(":")
    try:
        value = float(ratio) if sep else float("nan")
    except ValueError:
        value = float("nan")
    if mode.upper() not in ("POSES", "CURVES") or not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(
            f"{text}: expected MODE:RATIO, MODE poses or curves, RATIO in (0, 1)"
        )
    return mode.upper(), value


def _resolution(text: str) -> tuple[int, int]:
    """argparse type of ``--resolution WxH``."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad resolution {text!r} (e.g. 1280x720)") from None
    if w < 16 or h < 16 or w % 2 or h % 2:
        raise argparse.ArgumentTypeError(f"bad resolution {text!r} (even numbers, at least 16)")
    return w, h


def run_render(args) -> int:
    """A fresh empty scene, the comparison set-up of the clip, one render pass."""
    if args.out is None and args.png is None:
        raise UsageError("nothing to render: give --out video.mp4 and/or --png DIR")
    if args.every < 0:
        raise UsageError(f"--every must be at least 1 (0: the default), got {args.every}")
    if args.n_skip < 1:
        raise UsageError(f"-N must be at least 1, got {args.n_skip}")
    methods = args.methods if args.methods is not None else ([] if args.reduce else ["bezier_slerp"])
    import bpy

    from mocap_interp.blender import render

    setup = render.SetupOptions(
        args.asf, args.amc, n_skip=args.n_skip, methods=_methods_arg(methods) if methods else [],
        layout=args.layout, reductions=args.reduce, frames=args.frames, every=args.every or None,
        resolution=args.resolution, ground=args.ground,
    )  # fmt: skip
    options = render.RenderOptions(
        video=Path(args.out) if args.out else None, png_dir=Path(args.png) if args.png else None,
        every=args.every or None, resolution=args.resolution, engine=args.engine, aa=args.aa.upper(),
        shadows=args.shadows, overwrite=args.overwrite, progress=args.progress,
    )  # fmt: skip
    render.check_setup(setup)
    inputs = (args.asf, args.amc)
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    scene = bpy.context.scene
    first, last = args.frames or (scene.frame_start, scene.frame_end)
    span = dataclasses.replace(options, frame_start=first, frame_end=last, every=args.every or 1)
    render.check(scene, span, inputs=inputs, require_camera=False)
    comparison, every, timings = render.setup_files(setup)
    print(
        f"[render] set-up {timings['setup']:.2f} s (import {timings['import']:.2f}, interpolate "
        f"{timings['interpolate']:.2f}, scene {timings['build']:.2f}); {len(comparison.figures)} figures, "
        f"frames {comparison.frame_start}-{comparison.frame_end} every {every}"
    )
    result = render.render(scene, dataclasses.replace(options, every=every), inputs=inputs)
    where = ", ".join(str(p) for p in (result.video, result.png_dir) if p is not None)
    print(
        f"[render] {len(result.frames)} frames at {result.video_fps:g} fps in {result.seconds:.1f} s "
        f"({result.fps:.1f} frames/s) -> {where}"
    )
    return 0


# --- report ----------------------------------------------------------------------------


def add_report(sub) -> None:
    p = sub.add_parser(
        "report", help="analysis report: channel graphs, MPJPE against N, per-joint errors, report.md + CSV"
    )
    p.add_argument("files", nargs="+", metavar="ASF AMC", help="pairs of skeleton and motion files")
    p.add_argument(
        "-N", "--n-skip", dest="n_skip", type=int, default=20, help="N of the channel and joint graphs"
    )
    p.add_argument(
        "--ns", nargs="+", type=int, default=[5, 10, 20, 40, 60], help="Ns of the table and error graph"
    )
    p.add_argument("--methods", nargs="+", default=["all"], help="'all' or method ids (lower case)")
    p.add_argument("--joint", default="lfemur", help="joint of the first two channel graphs")
    p.add_argument("--axis", default="x", type=str.lower, choices=["x", "y", "z"], help="its rotation axis")
    p.add_argument(
        "--frames", type=_frame_range, default=None,
        help="AMC frames (from 1) of the channel graphs, e.g. 600-800 (default: 600-800, or a part of a "
        "shorter clip)",
    )  # fmt: skip
    p.add_argument(
        "--root-axis",
        default="z",
        type=str.lower,
        choices=["x", "y", "z"],
        help="the root translation graphed",
    )
    p.add_argument(
        "--root-frames", type=_frame_range, default=None,
        help="frames of the root graphs (default: 200-500, or a part of a shorter clip)",
    )  # fmt: skip
    p.add_argument("--keep-last", action=argparse.BooleanOptionalAction, default=True, help=KEEP_LAST)
    p.add_argument(
        "--blender-baseline",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="Blender's own F-curves as a row and a curve (default: when bpy is importable)",
    )
    p.add_argument(
        "--reduce", nargs="+", type=float, default=[], metavar="RATIO",
        help="key-reduction section at these fractions of keys kept, e.g. 0.025 0.048 0.091 (uniform keys, "
        "Reduce Keys POSES and CURVES, Blender's Decimate with the baseline)",
    )  # fmt: skip
    _add_gap_bench_options(
        p, "a Fill Gaps section at these gap lengths (frames): seeded random gaps per clip (as evaluate "
        "--gaps-bench), MPJPE on the gap frames per fill method, Blender's refill with the baseline, a graph "
        "of --joint --axis over a filled gap", trials=20, before=(("--gaps", "gaps_bench", "+"),),
    )  # fmt: skip
    p.add_argument("--out", default="report", help="output folder (default: report/)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help=NO_PROGRESS)
    p.set_defaults(func=run_report)


def run_report(args) -> int:
    if len(args.files) % 2:
        raise UsageError("give ASF AMC pairs")
    method_ids = _methods_arg(args.methods)
    use_blender = _bpy_available() if args.blender_baseline is None else args.blender_baseline
    if use_blender and not _bpy_available():
        raise UsageError("--blender-baseline needs the bpy module (Blender as a Python module)")
    _check_budgets(args.reduce)
    bench = _gap_bench(args)
    gap_lengths, gap_trials, gap_seed = bench or ((), args.gap_trials_default, 0)
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out {args.out}: is a file; expected a folder")
    from mocap_interp.io_asf_amc.files import refuse_inputs

    # (the folder is made by the report)
    for name in ("report.md", "report.csv", "reduction.csv", "gaps.csv"):
        refuse_inputs(out_dir / name, args.files)
    from mocap_interp.report import document as report  # matplotlib: imported here only

    pairs = list(zip(args.files[::2], args.files[1::2], strict=True))
    clips = []
    for asf_path, amc_path in pairs:
        skeleton, _motion, channels = _load_clip(asf_path, amc_path)
        if args.joint not in channels.names:
            raise UsageError(f"{Path(amc_path).name} has no joint {args.joint!r}")
        for n in {*args.ns, args.n_skip}:
            _check_n(n, channels, Path(amc_path).name)
        _check_frames(args.frames, channels, Path(amc_path).name)
        _check_frames(args.root_frames, channels, Path(amc_path).name)
        clips.append((Path(amc_path).stem, skeleton, channels, asf_path, amc_path))
    options = report.ReportOptions(
        methods=method_ids,
        ns=args.ns,
        n_graph=args.n_skip,
        keep_last=args.keep_last,
        budgets=args.reduce or [],
        graphs=dict(
            joint=args.joint, axis=args.axis, frames=args.frames, root_axis=args.root_axis,
            root_frames=args.root_frames,
        ),
        argv=getattr(args, "argv", None),
        gaps=list(gap_lengths),
        gap_trials=gap_trials,
        gap_seed=gap_seed,
    )  # fmt: skip
    path = report.make_report(
        clips,
        options,
        Path(args.out),
        blender=blender_baseline_factory() if use_blender else None,
        progress_factory=lambda total: Progress(total, enabled=args.progress),
    )
    print(path)
    return 0


# --- reduce ----------------------------------------------------------------------------


def add_reduce(sub) -> None:
    p = sub.add_parser(
        "reduce", help="keep the fewest Bezier keys (poses or per curve) that hold a budget or tolerance"
    )
    p.add_argument("asf", help="the skeleton (.asf)")
    p.add_argument("amc", help="the motion (.amc)")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument(
        "--ratio", type=float,
        help="the fraction of the frames kept as keys, in (0, 1), e.g. 0.048 (the panel's Ratio: keyframe "
        "points kept / (frames × channels))",
    )  # fmt: skip
    target.add_argument("--count", type=int, help="keyframe points kept, over every channel")
    target.add_argument("--tolerance-cm", type=float, help="joint error bound (cm), see --tolerance-kind")
    target.add_argument(
        "--tolerance-deg", type=float, help="joint angle error bound on every frame (degrees)"
    )
    p.add_argument(
        "--tolerance-kind",
        choices=["max", "mean"],
        default="max",
        help="--tolerance-cm bounds every frame's mean joint error (max) or the clip's (mean)",
    )
    p.add_argument("--mode", type=str.lower, choices=["poses", "curves"], default="poses",
                   help="poses: the same key frames on every channel; curves: keys per channel")  # fmt: skip
    p.add_argument(
        "--handles", type=str.lower, choices=["aligned", "free"], default="free",
        help="aligned: both handles of a key on one line (smooth, editable); free: each fitted on its own",
    )  # fmt: skip
    p.add_argument("-o", "--output", required=True, help="the dense reconstruction (AMC)")
    p.add_argument("--keys-out", help="also the kept keys and handles per channel (JSON, AMC frame numbers)")
    p.set_defaults(func=run_reduce)


def _reduce_target(args, n_frames: int, n_channels: int) -> dict:
    """The ``interp.reduce.reduce`` target arguments, checked by :func:`interp.reduce.check_target` in the
    command line's words (a :class:`UsageError` otherwise)."""
    from mocap_interp.interp.reduce import check_target

    tolerance, option = None, "--tolerance-cm"
    if args.tolerance_cm is not None:
        tolerance = (f"{args.tolerance_kind}_cm", args.tolerance_cm)
    elif args.tolerance_deg is not None:
        tolerance, option = ("max_deg", args.tolerance_deg), "--tolerance-deg"
    names = {"ratio": "--ratio", "count": "--count", "tolerance": option}
    try:
        check_target(
            n_frames, n_channels, ratio=args.ratio, count=args.count, tolerance=tolerance, names=names
        )
    except ValueError as exc:
        raise UsageError(f"{args.amc}: {exc}" if n_frames < 3 else str(exc)) from None
    if tolerance is not None:
        return {"tolerance": tolerance}
    return {"ratio": args.ratio} if args.ratio is not None else {"count": args.count}


def run_reduce(args) -> int:
    # freed memory not kept in the heap (no _keep_freed_memory): the clip's arrays are freed while others
    # of other sizes are made, and the windows' tables between them, so kept blocks would add up
    import contextlib
    import json

    from mocap_interp.interp import reduce as reduction
    from mocap_interp.interp.error_model import AmcErrorModel
    from mocap_interp.io_asf_amc.amc import write_amc
    from mocap_interp.io_asf_amc.files import atomic_write

    _outputs([args.output, args.keys_out], [args.asf, args.amc])
    skeleton, motion, channels = _load_clip(args.asf, args.amc)
    model = AmcErrorModel(skeleton, channels)
    del channels  # the model's values hold the frames (peak memory: one clip's angles less)
    target = _reduce_target(args, *model.values.shape)
    red = reduction.reduce(model, mode=args.mode, handles=args.handles, **target)
    values = red.evaluate()
    e = red.measure(values)["mpjpe"]
    red.measure = model.values = None  # measured: the capture's values go before the result's angles come
    rebuilt = model.to_channels(values)
    del values, model
    out = rebuilt.to_motion(skeleton, motion)
    del rebuilt, motion  # the text is written from ``out`` alone
    first = int(out.frame_numbers[0])
    # both files replaced together, once both are complete: a failure leaves both as they were
    with contextlib.ExitStack() as outputs:
        f = outputs.enter_context(atomic_write(args.output))
        write_amc(f, out, skeleton, precision=10)
        if args.keys_out:
            doc = {
                "asf": os.path.basename(args.asf),
                "amc": os.path.basename(args.amc),
                "mode": red.mode,
                "handles": red.handles,
                "n_frames": red.n_frames,
                "first_frame": first,
                "n_keys": red.n_keys,
                "channels": [
                    dict(name=n, **c.to_dict(first)) for n, c in zip(red.names, red.curves(), strict=True)
                ],
            }
            json.dump(doc, outputs.enter_context(atomic_write(args.keys_out, "w")))
    share = 100.0 * red.ratio
    if red.mode == "POSES":
        kept = f"{len(red.poses)} keys of {red.n_frames} frames ({share:.1f} %)"
    else:
        kept = f"{red.n_keys} keys on {red.n_channels} curves of {red.n_frames} frames ({share:.1f} %)"
    print(f"{red.mode}: {kept}; MPJPE {e.mean():.2f} cm, max {e.max():.2f} cm vs source", file=sys.stderr)
    return 0


# --- fill ------------------------------------------------------------------------------

FILL_EXAMPLES = """examples:
  cli.py fill 07-walk.asf 07_05-walk.amc --gaps lfemur:120-160,ltibia:120-160 -o walk_filled.amc
  cli.py fill 07-walk.asf 07_05-walk.amc --gaps all:200-279 --method pattern -o walk_filled.amc
  cli.py fill 135-martialArts.asf 135_06-martialArts.amc --glitches -o clean.amc"""


def fill_method_names() -> list[str]:
    from mocap_interp.interp.gaps import FILL_METHODS

    return [m.lower() for m in FILL_METHODS]


def add_fill(sub) -> None:
    p = sub.add_parser(
        "fill",
        help="refill missing or broken frames per bone (given gaps or found glitches), write an AMC",
        description="Refill the frames of the given gaps (or of the glitches found in the clip) per bone "
        "from the capture around them, and write the clip as AMC; every other value is copied exactly.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=FILL_EXAMPLES,
    )
    p.add_argument("asf")
    p.add_argument("amc")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument(
        "--gaps",
        metavar="BONE:FROM-TO[,...]",
        help="the missing frames: BONE a bone name or 'all', FROM and TO AMC frame numbers (from 1), both "
        "missing; gaps of one bone must not overlap",
    )
    which.add_argument(
        "--glitches",
        action="store_true",
        help="refill the frames the glitch finder flags (pops, Euler branch flips, frozen bones, dropouts "
        "to the rest pose); a line per glitch on stderr",
    )
    p.add_argument(
        "--method", "-m", default="auto", type=str.lower, choices=fill_method_names(),
        help="the interpolator of the registry, pattern (the best-matching stretch of the clip) or auto "
        "(per gap: pattern for long gaps where the clip repeats, else the C2 spline; default: %(default)s)",
    )  # fmt: skip
    p.add_argument("-o", "--output", required=True, help="the AMC written (never one of the inputs)")
    p.add_argument(
        "--digits",
        type=_digits,
        default=10,
        help="significant digits of the filled values (default: %(default)s; 0: the shortest text that "
        "reads back bit for bit); if a known value needs more digits, every value is written exactly",
    )
    layout = p.add_mutually_exclusive_group()
    layout.add_argument(
        "--force-3dof",
        action="store_true",
        help="write all of rx ry rz on every bone (:FORCE-ALL-JOINTS-BE-3DOF); the default when a "
        "quaternion method fills a 2-dof bone (its result generally leaves the bone's two dofs)",
    )
    layout.add_argument(
        "--project-dofs",
        action="store_true",
        help="write each bone's ASF dofs only, a 2-dof bone's filled rotations projected on its dofs",
    )
    p.add_argument("--no-progress", dest="progress", action="store_false", help=NO_PROGRESS)
    p.set_defaults(func=run_fill)


def _fill_gaps(args, skeleton, channels):
    """The gaps of ``--gaps`` (checked) or of the glitch finder."""
    from mocap_interp.interp import gaps, glitches

    if args.gaps is not None:
        try:
            return gaps.parse_gaps(args.gaps, channels.names, channels.n_frames)
        except ValueError as exc:
            raise UsageError(f"--gaps: {exc}") from None
    found = glitches.find(channels, skeleton=skeleton)
    for g in found:
        print(f"glitch: {g.bone} frames {g.first + 1}-{g.last + 1} ({g.kind}, score {g.score:.1f})",
              file=sys.stderr)  # fmt: skip
    return found


#: ``fill`` shows a progress bar from this many runs of frames to fill (a long clip's glitches).
FILL_PROGRESS_MIN = 50


def run_fill(args) -> int:
    # freed memory not kept in the heap (no _keep_freed_memory): the glitch finder's windows and pattern
    # fill's stretches are freed while the clip's arrays stay, so kept blocks would add up

    from mocap_interp.interp import gaps, kinematics
    from mocap_interp.interp.channels import motion_template
    from mocap_interp.io_asf_amc.amc import write_amc
    from mocap_interp.io_asf_amc.files import atomic_write

    _output(args.output, (args.asf, args.amc))
    skeleton, motion, channels = _load_clip(args.asf, args.amc)
    motion = motion_template(motion)  # the values are the channels' now (peak memory: a clip's less)
    found = _fill_gaps(args, skeleton, channels)
    if not found:
        _warn("no gaps to fill: the output is a copy of the input")
    three = _three_dof_layout(args, skeleton, sorted({g.bone for g in found}), forced=args.force_3dof)
    bar = []  # the progress bar, made once the number of runs to fill is known

    def progress(done: int, total: int) -> None:
        if not bar:
            bar.append(Progress(total, enabled=args.progress and total >= FILL_PROGRESS_MIN))
        bar[0].step()

    result = gaps.fill(
        channels,
        found,
        args.method,
        full_3dof=three,
        in_place=True,
        progress=progress,
        chain=kinematics.chain(skeleton, channels.names),
    )
    for f in result.filled:
        bones = "all bones" if len(f.bones) == channels.n_bones else ", ".join(f.bones)
        print(f"filled frames {f.first + 1}-{f.last + 1} of {bones}: {f.method.lower()}", file=sys.stderr)
    index, filled, result = {n: b for b, n in enumerate(channels.names)}, result.mask, result.channels
    del channels  # filled in place: the result's arrays are the source's
    out = result.to_motion(skeleton, motion, force_3dof=three)
    del result, motion  # the text is written from ``out`` alone
    digits = args.digits
    precision = None
    if 0 < digits < 17 and all(
        _reads_back(v[~filled[:, index[n]]] if n in index else v, digits) for n, v in out.channels.items()
    ):
        precision = digits
    with atomic_write(args.output) as f:
        write_amc(f, out, skeleton, force_3dof=three, precision=precision)
    return 0


def _add_gap_bench_options(p, what: str, *, trials: int, before=()) -> None:
    """The gap benchmark's options, spelt alike by evaluate, report and study: ``--gaps-bench [LENGTH
    ...]`` (no lengths: :data:`report.gap_bench.LENGTHS`), ``--gap-trials``, ``--gap-seed``; ``before``:
    ``(option, dest, nargs)`` of a command's earlier spellings, still read, not shown."""
    p.add_argument("--gaps-bench", nargs="*", type=int, metavar="LENGTH", default=None,
                   help=f"{what} (default lengths: 5 10 20 40 80)")  # fmt: skip
    p.add_argument("--gap-trials", type=int, default=None, metavar="N",
                   help=f"gaps per length and clip for --gaps-bench (default: {trials})")  # fmt: skip
    p.add_argument("--gap-seed", type=int, default=None, metavar="SEED",
                   help="the seed of --gaps-bench's gaps (default: 0)")  # fmt: skip
    for option, dest, nargs in before:
        p.add_argument(
            option, dest=dest, type=int, nargs=nargs, default=argparse.SUPPRESS, help=argparse.SUPPRESS
        )
    p.set_defaults(gap_trials_default=trials)


def _gap_bench(args) -> tuple[tuple[int, ...], int, int] | None:
    """``--gaps-bench``'s lengths, trials and seed (checked), or None without it."""
    from mocap_interp.report.gap_bench import LENGTHS

    options = (("--gap-trials", args.gap_trials), ("--gap-seed", args.gap_seed))
    given = [o for o, v in options if v is not None]
    if args.gaps_bench is None:
        if given:
            raise UsageError(f"{given[0]} goes with --gaps-bench")
        return None
    lengths = tuple(args.gaps_bench or LENGTHS)
    trials = args.gap_trials_default if args.gap_trials is None else args.gap_trials
    seed = 0 if args.gap_seed is None else args.gap_seed
    if min(lengths) < 1:
        raise UsageError(f"--gaps-bench {min(lengths)}: expected gap lengths of at least 1 frame")
    if trials < 1:
        raise UsageError(f"--gap-trials {trials}: expected at least 1 gap per length and clip")
    if seed < 0:
        raise UsageError(f"--gap-seed {seed}: expected a seed of 0 or more")
    return lengths, trials, seed


def run_gap_bench(args, lengths, trials: int, seed: int) -> int:
    """``evaluate --gaps-bench LENGTH ...`` (:func:`report.gap_bench.gap_rows`)."""
    from mocap_interp.arguments import method_ids
    from mocap_interp.io_asf_amc.files import atomic_write
    from mocap_interp.report import gap_bench

    if len(args.files) % 2:
        raise UsageError("give ASF AMC pairs")
    try:
        methods = method_ids(args.methods, [m.upper() for m in fill_method_names()])
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.frames or args.reduce:
        raise UsageError("--gaps-bench runs on whole clips, without --frames or --reduce")
    if args.csv:
        _output(args.csv, args.files)
    if args.blender_baseline and not _bpy_available():
        raise UsageError("--blender-baseline needs the bpy module (Blender as a Python module)")
    pairs = list(zip(args.files[::2], args.files[1::2], strict=True))
    clips = [(Path(amc).stem, *_load_clip(asf, amc)[::2]) for asf, amc in pairs]
    baseline = None
    if args.blender_baseline:
        BlenderClip = blender_baseline_factory()
        files = {Path(amc).stem: (asf, amc) for asf, amc in pairs}
        by_name = {name: channels for name, _skeleton, channels in clips}
        opened = {}

        def baseline(name, schedule):
            if name not in opened:
                for other in opened.values():
                    other.remove()  # one clip in Blender at a time
                opened.clear()
                opened[name] = BlenderClip(*files[name])
            return opened[name].interpolate(by_name[name], schedule)

    progress = Progress(len(pairs) * len(lengths) * trials, enabled=args.progress)
    rows = gap_bench.gap_rows(clips, methods, lengths, trials=trials, seed=seed, baseline=baseline,
                              progress=progress)  # fmt: skip
    print(gap_bench.markdown(rows))
    if args.csv:
        import csv

        with atomic_write(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else list(gap_bench.GAP_COLUMNS))
            w.writeheader()
            w.writerows(rows)
    return 0


# --- study -----------------------------------------------------------------------------


def add_study(sub) -> None:
    p = sub.add_parser(
        "study", help="the study over a whole database (folders/globs of AMC), resumable, pool or Dask"
    )
    p.add_argument(
        "inputs", nargs="+", metavar="DIR_OR_GLOB", help="folders (searched deep), .amc files or globs"
    )
    p.add_argument("--methods", nargs="+", default=["all"], help="'all' or method ids (lower case)")
    p.add_argument(
        "-N", "--n-skip", dest="n_skip", nargs="+", type=int, default=[5, 10, 20, 40],
        help="frames dropped between keys",
    )  # fmt: skip
    p.add_argument("--keep-last", action=argparse.BooleanOptionalAction, default=True, help=KEEP_LAST)
    p.add_argument(
        "--reduce", nargs="+", type=float, default=[], metavar="RATIO",
        help="also key reduction (POSES and CURVES) at these budgets, e.g. 0.025 0.048 0.091 (≈ N 40 20 10)",
    )  # fmt: skip
    _add_gap_bench_options(
        p, "also the gap benchmark per clip at these lengths (as evaluate --gaps-bench, without Blender): "
        "seeded random gaps, half whole-body, half one limb, refilled by the methods, pattern fill and auto; "
        "MPJPE on the gap frames into gaps.csv, and study.md's Fill Gaps section (the mean over the clips)",
        trials=20, before=(("--gap-lengths", "gap_lengths", "+"), ("--seed", "gap_seed", None)),
    )  # fmt: skip
    p.add_argument("--out", default="results", help="results folder (default: results/); rerun to resume")
    p.add_argument(
        "--workers", type=int, default=None,
        help="processes (default: the number of cores; never more than cores or clips)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", help="local (a Dask LocalCluster) or tcp://HOST:PORT (a running Dask cluster)"
    )
    p.add_argument("--asf", help="one skeleton for every clip (default: NN.asf beside NN_MM.amc)")
    p.add_argument("--index", help="the CMU index text (01_01<TAB>description): a table per category")
    p.add_argument("--parquet", action="store_true", help="also results/study.parquet (needs pyarrow)")
    p.add_argument("--no-progress", dest="progress", action="store_false", help=NO_PROGRESS)
    p.set_defaults(func=run_study)


def _gap_bench_options(args) -> dict:
    """``--gaps-bench``'s part of the study's options (checked): gap lengths, trials, seed."""
    before = getattr(args, "gap_lengths", None)  # the lengths' earlier spelling, --gap-lengths
    if before is not None:
        if args.gaps_bench is None:
            raise UsageError("--gap-lengths goes with --gaps-bench")
        args.gaps_bench = args.gaps_bench or before
    bench = _gap_bench(args)
    if bench is None:
        return {}
    lengths, trials, seed = bench
    return {"gaps": lengths, "gap_trials": trials, "gap_seed": seed}


def run_study(args) -> int:
    from mocap_interp.study.engines import check_scheduler
    from mocap_interp.study.runner import run_study as study
    from mocap_interp.study.task import StudyOptions

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, not {args.workers}")
    if any(n < 1 for n in args.n_skip):
        raise UsageError(f"-N must be at least 1 (frames dropped between keys), not {min(args.n_skip)}")
    _check_budgets(args.reduce)
    if args.parquet and importlib.util.find_spec("pyarrow") is None:
        raise UsageError("--parquet needs pyarrow (pip install pyarrow); study.csv is written without it")
    try:
        check_scheduler(args.scheduler)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.scheduler not in (None, "processes"):
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError(
                "--scheduler needs Dask distributed: pip install -r requirements/study.txt"
            ) from None
    options = StudyOptions(
        tuple(_methods_arg(args.methods)), tuple(args.n_skip), args.keep_last, tuple(args.reduce),
        **_gap_bench_options(args),
    )  # fmt: skip
    try:
        run = study(
            args.inputs, options, args.out, asf=args.asf, workers=args.workers, scheduler=args.scheduler,
            index=args.index, parquet=args.parquet, progress=args.progress, warn=_warn,
        )  # fmt: skip
    except FileNotFoundError as exc:  # a pattern, --asf or --index that names nothing usable
        raise UsageError(str(exc)) from None
    duplicates = f", {run.duplicates} duplicate(s) of another clip" if run.duplicates else ""
    print(
        f"[study] {run.clips} clip(s): {run.studied} studied, {run.skipped} already done, "
        f"{len(run.failures)} failed{duplicates}, {run.seconds:.1f} s -> {run.out / 'study.md'}",
        file=sys.stderr,
    )
    return 0


# --- entry -----------------------------------------------------------------------------

SUBCOMMANDS = [
    add_interpolate,
    add_evaluate,
    add_render,
    add_report,
    add_reduce,
    add_study,
    add_fill,
]  # later: import


class _Parser(argparse.ArgumentParser):
    """argparse with errors on one line (``cli.py interpolate: error: …``), exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (--help: the options)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cli.py", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in SUBCOMMANDS:
        add(sub)
    for command, subparser in sub.choices.items():
        _with_examples(command, subparser)
    return parser


_PROG = ["cli.py"]  # "cli.py SUBCOMMAND" once known: the prefix of every message


def _warn(message: str) -> None:
    print(f"{_PROG[0]}: warning: {message}", file=sys.stderr)


MAX_WARNINGS = 5  # shown of the warnings of a run, then their count (as the Blender importer reports them)
_WARNINGS = [0]


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _WARNINGS[0] += 1
    if _WARNINGS[0] <= MAX_WARNINGS:
        _warn(str(message))  # one line, without the source line warnings.warn would print


def _flush_warnings() -> None:
    """The count of the warnings not shown (past :data:`MAX_WARNINGS`)."""
    if _WARNINGS[0] > MAX_WARNINGS:
        _warn(f"… and {_WARNINGS[0] - MAX_WARNINGS} more warnings")
    _WARNINGS[0] = 0


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread so that every ``finally`` (temporary files, worker
    processes) runs."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_RECEIVED = [0]  # the signal that ends the run: an import it broke may raise ImportError instead


def _on_stop(signum, frame):
    _RECEIVED[0] = signum
    raise Terminated(signum)


def _on_interrupt(signum, frame):
    _RECEIVED[0] = signum
    raise KeyboardInterrupt


def _error_line(exc: BaseException) -> tuple[str, int]:
    """The one-line message and exit status of an exception that ends a subcommand.

    The one argument-error path: :class:`UsageError`, a refused output
    (:class:`OutputError`), a bad input file (:class:`AcclaimFormatError`) and
    ``ValueError`` from a check exit 2; an I/O failure (``OSError``, an engine
    that cannot start) exits 1.
    """
    from mocap_interp.io_asf_amc.errors import AcclaimFormatError
    from mocap_interp.io_asf_amc.files import OutputError

    if isinstance(exc, AcclaimFormatError | UsageError | OutputError):
        return str(exc), EXIT_USAGE
    if isinstance(exc, OSError):
        what = exc.strerror or str(exc)
        where = exc.filename if exc.filename is not None else ""
        return (f"{where}: {what}" if where else what), EXIT_IO
    if isinstance(exc, MemoryError):
        return "out of memory", EXIT_IO
    if type(exc).__name__ == "EngineError":  # study.engines: no Dask, no scheduler at the address
        return str(exc), EXIT_IO
    if isinstance(exc, ValueError | KeyError | IndexError | RecursionError):
        text = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        return f"{text}", EXIT_USAGE
    return f"internal error: {type(exc).__name__}: {exc} (--debug: the traceback)", EXIT_IO


def main(argv: list[str] | None = None) -> int:
    """Run a subcommand; errors are one line on stderr (``--debug``: the traceback) and an exit status.

    2: bad input file or arguments; 1: an I/O failure; 130 / 143 / 129: SIGINT / SIGTERM / SIGHUP
    (temporary files removed, worker processes ended, every existing output intact).
    """
    import warnings

    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    argv = list(argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    previous = {}
    try:
        args = build_parser().parse_args(argv)  # a signal until here: _stop_while_starting (no output yet)
        args.argv = argv
        _PROG[0] = f"cli.py {args.command}"
        try:  # from here on a signal raises, so that every ``finally`` (temporary files, workers) runs
            previous = {s: _signal.getsignal(s) for s in STOP_SIGNALS}
            _handle([s for s in STOP_SIGNALS if s != _signal.SIGINT], _on_stop)
            _handle([_signal.SIGINT], _on_interrupt)
        except ValueError:  # not the main thread (the CLI run from a test's thread): no handlers
            previous = {}
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.showwarning = _show_warning
            try:
                return int(args.func(args) or 0)
            finally:
                _flush_warnings()
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"{_PROG[0]}: interrupted (SIGINT); nothing was left half-written", file=sys.stderr)
        return 128 + _signal.SIGINT
    except Terminated as stop:
        if debug:
            raise
        name = STOP_NAMES.get(stop.signum, stop.signum)
        print(f"{_PROG[0]}: terminated ({name}); nothing was left half-written", file=sys.stderr)
        return 128 + stop.signum
    except Exception as exc:
        if debug:
            raise
        if _RECEIVED[0]:  # the signal surfaced as another exception (e.g. in a C extension's import)
            name = STOP_NAMES.get(_RECEIVED[0], _RECEIVED[0])
            print(f"{_PROG[0]}: interrupted ({name}); nothing was left half-written", file=sys.stderr)
            return 128 + _RECEIVED[0]
        message, status = _error_line(exc)
        print(f"{_PROG[0]}: error: {message}", file=sys.stderr)
        return status
    finally:
        for s, handler in previous.items():
            if handler is not None:
                _signal.signal(s, handler)


if __name__ == "__main__":
    status = main()
    # the run is over, its outputs complete: a signal now (while Python shuts down, with its default
    # handlers back) would only turn the exit status into "killed"
    _signal.pthread_sigmask(_signal.SIG_BLOCK, STOP_SIGNALS)
    sys.exit(status)
