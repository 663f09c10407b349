"""``cosim plot DIR [DIR ...]``: the runs of several ``cosim run`` folders overlaid in one
figure (e.g. passive against ft against nocomp)."""

from __future__ import annotations

import json
from pathlib import Path

from matplotlib.backend_bases import FigureCanvasBase

from cosim.cli.common import EXIT_OK, check_writable, subcommand_parser
from cosim.engine.outputs import FILE_NAMES, units_sidecar
from cosim.errors import ConfigurationError
from cosim.study.run_figure import describe_run, plot_runs, view_of_file

HELP = "overlay the runs of several cosim run folders in one figure"
DESCRIPTION = """\
Overlay the runs of several cosim run output folders in one figure.

Road, body displacement, body acceleration and its ISO 2631 W_k-weighted value, stroke
against its limit, tire-load ratio against 1, and the force U and U(t - tau), one colour
per run."""
EXAMPLES = """\
  cosim run --controller passive --out passive && cosim run --out ft
  cosim plot passive ft --out compare.png"""


def add_parser(subparsers):
    p = subcommand_parser(subparsers, "plot", HELP, DESCRIPTION, EXAMPLES)
    p.add_argument("runs", nargs="+", metavar="DIR", help="a folder written by cosim run")
    p.add_argument("--out", default="runs.png", metavar="FILE",
                   help="the figure; its suffix gives the format (png, pdf, svg ...; .png "
                        "added to a name without one) (default: runs.png)")
    p.add_argument("--label", action="append", default=[], metavar="TEXT",
                   help="a legend label per folder, in order (default: the folder's "
                        "controller and name)")
    return cmd_plot


def _result_file(folder: Path) -> Path:
    for fmt in ("csv", "npz", "mdf4"):
        path = folder / FILE_NAMES[fmt]
        if path.is_file():
            return path
    raise ConfigurationError(f"{folder} holds no result file ({', '.join(FILE_NAMES.values())});"
                             f" is it a folder written by cosim run?")


def figure_path(out: str) -> Path:
    """The file ``--out`` names: ``.png`` added to a name without a suffix (as matplotlib
    would, silently), a suffix matplotlib cannot write refused."""
    path = Path(out)
    if not path.suffix:
        return path.with_name(path.name + ".png")
    formats = FigureCanvasBase.get_supported_filetypes()
    if path.suffix[1:].lower() not in formats:
        raise ConfigurationError(f"--out {out}: cannot draw a figure as {path.suffix!r}; use "
                                 f"one of {', '.join('.' + f for f in sorted(formats))}.")
    return path


def cmd_plot(args) -> int:
    if args.label and len(args.label) != len(args.runs):
        raise ConfigurationError(f"--label given {len(args.label)} times for {len(args.runs)} "
                                 f"folders; give one per folder or none.")
    out = check_writable(figure_path(args.out), kind="file")
    views, titles = [], []
    for i, folder in enumerate(map(Path, args.runs)):
        path = _result_file(folder)
        metrics_path = folder / "metrics.json"
        metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        settings = {k: v.get("value") for k, v in metrics.get("settings", {}).items()}
        step = settings.get("step") or 1e-3
        rows = round((metrics.get("end_time") or 0.0) / step) + 1
        sidecar = units_sidecar(path)
        units = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
        label = args.label[i] if args.label else f"{settings.get('controller', '?')} " \
                                                 f"({folder.name})"
        views.append(view_of_file(label, path, units, rows, step, settings.get("controller")))
        titles.append(f"{folder.name}: {describe_run(metrics)}")
    title = "\n".join(titles)
    print(f"wrote {plot_runs(views, out, title=title)}")
    return EXIT_OK
