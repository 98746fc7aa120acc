"""``drive-il export onnx``: a saved student for runtimes outside drive-il."""

from __future__ import annotations

import argparse
from pathlib import Path

from drive_il.jobs.folder import claimed_file

ONNX_HELP = """Write STUDENT's whole decision as one ONNX file (opset 17): the sensor's array in, the action out.
Inputs: observation, float32 (B, *sensor shape); previous_observation, the array one decision earlier (the
observation itself at an episode's first decision), for students with held lane slots only. Outputs:
action (int64 (B,) meta-action indices, veto applied; or float64 (B, 2) acceleration [m/s^2], steering
[rad]) and outputs (float32, the network's head: logits, then collision logits). Features, normalisation,
MLP and safety veto are all in the graph: nothing is left to compute outside it."""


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
