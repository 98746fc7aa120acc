"""Out to other tools: ``drive-il logs export`` (imitation's npz, Minari) and ``drive-il export onnx`` (a student)."""

from __future__ import annotations

import argparse
from pathlib import Path

from drive_il.jobs.folder import claimed_file

ONNX_HELP = """Write STUDENT's whole decision as one ONNX file (opset 17): the sensor's array in, the action out.
Inputs: observation, float32 (B, *sensor shape); previous_observation, the array one decision earlier (the
observation itself at an episode's first decision), for students with held lane slots only (held2 lane
slots also take previous_observation_2, two decisions earlier). Outputs:
action (int64 (B,) meta-action indices, veto applied; or float64 (B, 2) acceleration [m/s^2], steering
[rad]) and outputs (float32, the network's head: logits, then collision logits). Features, normalisation,
MLP and safety veto are all in the graph: nothing is left to compute outside it."""


def _cmd_logs_export(args: argparse.Namespace) -> int:
    from drive_il.recording.export import export_npz

    out, logs = Path(args.out), [Path(f) for f in args.files]
    if args.format == "minari":  # --out is Minari's datasets root, shared with other datasets: no claim on it
        from drive_il.recording.minari_export import export_minari

        n = export_minari(logs, out, args.dataset_id, force=args.force)
        print(f"wrote {out / args.dataset_id}: {n} steps (minari; MINARI_DATASETS_PATH={out})")
        return 0
    with claimed_file(out, force=args.force):
        n = export_npz(logs, out)
    print(f"wrote {out}: {n} transitions ({args.format})")
    return 0


def add_logs_export(log_commands) -> None:
    """Register ``logs export`` on the ``logs`` subparsers."""
    log_export = log_commands.add_parser(
        "export",
        help="the logs' labelled states for other tools (imitation's Transitions as npz, a Minari dataset)",
    )
    log_export.add_argument("files", nargs="+", metavar="LOG")
    log_export.add_argument("--format", choices=("npz", "minari"), default="npz")
    log_export.add_argument(
        "--out",
        required=True,
        metavar="PATH",
        help="npz: the file; minari: the datasets folder (MINARI_DATASETS_PATH)",
    )
    log_export.add_argument(
        "--dataset-id", default="drive_il/demo-v0", help="minari only: the id minari.load_dataset opens"
    )
    log_export.add_argument(
        "--force", action="store_true", help="replace an existing --out file (minari: the dataset of that id)"
    )
    log_export.set_defaults(run=_cmd_logs_export)


def _cmd_export_onnx(args: argparse.Namespace) -> int:
    from drive_il.learning.onnx_export import export_onnx, require_onnx

    require_onnx()
    out = Path(args.out)
    with claimed_file(out, force=args.force):
        export_onnx(Path(args.student), out)
    print(f"wrote {out}: {args.student} as ONNX ({out.stat().st_size:,} bytes)")
    return 0


def add_commands(commands) -> None:
    """Register ``export onnx`` on the top-level subparsers."""
    export = commands.add_parser("export", help="a student for other runtimes (ONNX)")
    formats = export.add_subparsers(dest="export_command", required=True, metavar="FORMAT")
    onnx = formats.add_parser("onnx", help="the student's decision as one ONNX file", description=ONNX_HELP)
    onnx.add_argument("student", metavar="STUDENT", help="a student folder (card.json, weights.safetensors)")
    onnx.add_argument("--out", required=True, metavar="FILE.onnx")
    onnx.add_argument("--force", action="store_true", help="replace an existing --out file")
    onnx.set_defaults(run=_cmd_export_onnx)
