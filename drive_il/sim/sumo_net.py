"""SUMO networks for the libsumo backend: building plain XML with netconvert, caching, lane geometry.

The World frame of the SUMO backend is SUMO's network frame **mirrored in y**
(``(x, y) -> (x, -y)``). SUMO's frame is mathematical (y up, lane 0 rightmost);
the World convention the sensors and the planner share is highway-env's (y grows
to the right of travel, lane index 0 leftmost, LANE_LEFT lowers the index). The
mirror makes both hold without the planner knowing which simulator it drives:
``index_in_segment = lanes_of_edge - 1 - sumo_lane_index`` and lateral offsets
are positive to the right of travel.
"""

from __future__ import annotations

import bisect
import contextlib
import hashlib
import itertools
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drive_il.config_sumo import SumoConfig
from drive_il.errors import BackendError
from drive_il.sim.world import Lane

NETCONVERT_OPTIONS = ("--no-turnarounds", "true")
"""No turnarounds: a highway has none."""


def netconvert_options(config: SumoConfig) -> tuple[str, ...]:
    """By default no internal junction lanes: a vehicle goes from one edge straight onto the next, so
    every lane the planner sees belongs to a real road segment (highways, ramps). ``internal_lanes``
    keeps them, for junctions where crossing paths must meet inside the junction."""
    return ("--no-internal-links", "false" if config.internal_lanes else "true", *NETCONVERT_OPTIONS)


def sumo_binary(name: str) -> str:
    """Path of a SUMO executable from the eclipse-sumo package (never a hand-installed one)."""
    import sumo

    path = Path(sumo.SUMO_HOME) / "bin" / name
    if not path.is_file():
        raise BackendError(f"the eclipse-sumo package has no {name} at {path}")
    return str(path)


def _digest(paths: list[str], extra: str) -> str:
    h = hashlib.sha256(extra.encode())
    for path in paths:
        h.update(Path(path).read_bytes())
    return h.hexdigest()[:20]


def network_file(config: SumoConfig) -> Path:
    """The ``.net.xml`` to load: the given one, or the plain network built once and cached by content."""
    if config.network.endswith(".net.xml"):
        return Path(config.network)
    inputs = [p for p in (config.network, config.edges, config.connections) if p is not None]
    from importlib.metadata import version

    options = netconvert_options(config)
    key = _digest(inputs, f"{version('eclipse-sumo')} {' '.join(options)}")
    cache = Path(config.cache_dir)
    target = cache / f"{Path(config.network).name.removesuffix('.nod.xml')}-{key}.net.xml"
    if target.is_file():
        return target
    cache.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(f".{os.getpid()}.tmp")
    command = [sumo_binary("netconvert"), "--node-files", config.network, "--edge-files", config.edges]
    if config.connections is not None:
        command += ["--connection-files", config.connections]
    command += [*options, "--output-file", str(partial), "--no-warnings", "true"]
    done = subprocess.run(command, capture_output=True, text=True, check=False, env=sumo_env())
    if done.returncode != 0 or not partial.is_file():
        partial.unlink(missing_ok=True)
        errors = [line for line in done.stderr.splitlines() if line.startswith("Error")]
        raise BackendError(f"netconvert failed on {Path(config.network).name}: {(errors or ['?'])[0]}")
    partial.replace(target)  # atomic: parallel workers never read a half-written network
    return target


@contextlib.contextmanager
def sumo_stderr() -> Iterator[list[str]]:
    """The lines SUMO prints on the process's stderr meanwhile, collected instead of shown.

    libsumo's exception for a failed load says only "Process Error"; SUMO writes the reason
    (an unknown edge in a route file, say) straight to file descriptor 2. Collected, it becomes
    the reason of the error episode, and the user's terminal gets one line instead of SUMO's.
    What SUMO prints during a load that succeeds is passed on to stderr unchanged.
    """
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        failed = True
        try:
            yield lines
            failed = False
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            text = capture.read().decode("utf-8", errors="replace")
            lines += text.splitlines()
            if text and not failed:
                sys.stderr.write(text)


def sumo_reason(exc: Exception, printed: list[str]) -> str:
    """SUMO's first error line when it printed one (see :func:`sumo_stderr`), else the exception's text."""
    errors = [line.strip() for line in printed if line.startswith("Error")]
    return errors[0] if errors else str(exc)


def sumo_env() -> dict[str, str]:
    """The environment for SUMO tools: SUMO_HOME from the package, so they find their data files."""
    import sumo

    return {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}


@dataclass(frozen=True, eq=False)
class LaneGeometry:
    """A lane's centre line in the World frame with its arc length, for projecting points onto it."""

    points_m: np.ndarray
    """``(M, 2)`` World-frame points."""
    s_m: np.ndarray
    """``(M,)`` arc length at each point."""
    heading_rad: np.ndarray
    """``(M-1,)`` heading of each piece."""

    @classmethod
    def of(cls, points_m: np.ndarray) -> LaneGeometry:
        d = np.diff(points_m, axis=0)
        return cls(
            points_m,
            np.concatenate([[0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))]),
            np.arctan2(d[:, 1], d[:, 0]),
        )

    def heading_at(self, s_m: float) -> float:
        piece = min(max(bisect.bisect_right(self.s_list, float(s_m)) - 1, 0), len(self.heading_rad) - 1)
        return float(self.heading_rad[piece])

    def project(self, point_m: np.ndarray) -> tuple[float, float, float]:
        """``(s, lateral, heading)`` of the nearest point: lateral positive to the frame's +y of the lane.

        Plain Python over the pieces: lanes have few points, and this runs every SUMO step.
        """
        px, py = float(point_m[0]), float(point_m[1])
        best = (math.inf, 0)
        for k, ((ax, ay), (bx, by)) in enumerate(itertools.pairwise(self.points_list)):
            dx, dy = bx - ax, by - ay
            t = min(max(((px - ax) * dx + (py - ay) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0), 1.0)
            d = math.hypot(px - ax - t * dx, py - ay - t * dy)
            if d < best[0]:
                best = (d, k)
        k = best[1]
        h = float(self.heading_rad[k])
        ax, ay = self.points_list[k]
        rx, ry = px - ax, py - ay
        return self.s_list[k] + rx * math.cos(h) + ry * math.sin(h), -rx * math.sin(h) + ry * math.cos(h), h

    @property
    def points_list(self) -> list[tuple[float, float]]:
        return self._points

    @property
    def s_list(self) -> list[float]:
        return self._s

    def __post_init__(self) -> None:
        object.__setattr__(self, "_points", [tuple(p) for p in self.points_m.tolist()])
        object.__setattr__(self, "_s", self.s_m.tolist())


@dataclass(frozen=True, eq=False)
class RoadNetwork:
    """The lanes of a SUMO network as World lanes, with lookups by SUMO id."""

    lanes: tuple[Lane, ...]
    geometry: tuple[LaneGeometry, ...]
    lane_ids: dict[str, int]
    """SUMO lane id -> index into :attr:`lanes`."""
    edge_lanes: dict[str, tuple[int, ...]]
    """SUMO edge id -> its lanes' indices, SUMO lane index order."""
    links: tuple[tuple[tuple[int, str], ...], ...] = ()
    """Per lane, SUMO's connections out of it in the network file's order: ``(next lane, to edge)``, the
    next lane being the junction's internal lane where the network has them (else the to-lane) and the
    to edge the normal edge the connection leads onto. What routes are followed through."""

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        points = np.concatenate([g.points_m for g in self.geometry])
        return points.min(axis=0), points.max(axis=0)

    def is_internal(self, lane: int) -> bool:
        """Whether ``lane`` lies inside a junction (SUMO names internal edges ``:junction_n``)."""
        return self.lanes[lane].segment.startswith(":")


MAJOR_LINK_STATES = frozenset("MO=")
"""SUMO link states with the right of way (major, off/uncontrolled, equal); the others yield."""


def mirror(points: np.ndarray) -> np.ndarray:
    """SUMO network frame <-> World frame (its own inverse)."""
    out = np.array(points, np.float64, copy=True)
    out[..., 1] = -out[..., 1]
    return out


def read_network(path: Path) -> RoadNetwork:
    """Lanes, centre lines, successors and priorities of every vehicle edge of ``path``.

    Normal edges come first, in the file's order, then the junctions' internal edges where the
    network has them (netconvert without ``--no-internal-links``): a vehicle crossing a junction is
    then on a lane of the World, and a normal lane's successors are the internal lanes it leads to.
    A normal lane's priority is its edge's; an internal lane's is its incoming edge's, one less
    where SUMO's link must yield (a minor link: a turn across oncoming traffic, a minor road).
    """
    import sumolib

    try:
        net = sumolib.net.readNet(str(path), withInternal=True)
    except Exception as exc:  # sumolib raises whatever its XML parser raised
        raise BackendError(f"{path}: not a readable SUMO network ({type(exc).__name__}: {exc})") from None
    normal = [e for e in net.getEdges(withInternal=False) if e.getFunction() in ("", "normal")]
    internal = [e for e in net.getEdges() if e.getFunction() == "internal"]
    order = [(e, lane) for e in (*normal, *internal) for lane in e.getLanes()]
    lane_ids = {lane.getID(): n for n, (_, lane) in enumerate(order)}
    via_priority = {
        c.getViaLaneID(): e.getPriority() - (0 if c.getState() in MAJOR_LINK_STATES else 1)
        for e in normal
        for lane in e.getLanes()
        for c in lane.getOutgoing()
        if c.getViaLaneID()
    }
    for lane in (lane for e in internal for lane in e.getLanes()):  # an internal junction's second part
        for c in lane.getOutgoing():
            if c.getViaLaneID() and lane.getID() in via_priority:
                via_priority.setdefault(c.getViaLaneID(), via_priority[lane.getID()])
    lanes, geometry, edge_lanes, links = [], [], {}, []
    for n, (edge, lane) in enumerate(order):
        points = mirror(np.asarray(lane.getShape(), np.float64)[:, :2])
        count = len(edge.getLanes())
        out = tuple(
            (lane_ids.get(c.getViaLaneID(), lane_ids[c.getToLane().getID()]), c.getTo().getID())
            for c in lane.getOutgoing()
            if c.getToLane().getID() in lane_ids
        )
        links.append(out)
        lanes.append(
            Lane(
                id=n,
                key=lane.getID(),
                segment=edge.getID(),
                index_in_segment=count - 1 - lane.getIndex(),
                centerline_m=points,
                width_m=float(lane.getWidth()),
                speed_limit_mps=float(lane.getSpeed()),
                length_m=float(lane.getLength()),
                successor_ids=tuple(dict.fromkeys(next_lane for next_lane, _ in out)),
                priority=int(via_priority.get(lane.getID(), edge.getPriority())),
            )
        )
        geometry.append(LaneGeometry.of(points))
        edge_lanes.setdefault(edge.getID(), []).append(n)
    return RoadNetwork(
        tuple(lanes), tuple(geometry), lane_ids, {k: tuple(v) for k, v in edge_lanes.items()}, tuple(links)
    )


def _xml_root(path: str):
    import xml.etree.ElementTree as ET

    return ET.parse(path).getroot()


def check_sumo(config: SumoConfig) -> list[tuple[str, str]]:
    """Problems ``(field, message)`` with the section's files, found without starting SUMO.

    Each file must exist and be XML of the expected kind; the ego's vType must be defined in a
    route file and its route's edges must exist in the network.
    """
    import xml.etree.ElementTree as ET

    expected = {"network": ("net", "nodes"), "edges": ("edges",), "connections": ("connections",)}
    roots: dict[str, object] = {}
    problems = []
    for field, path in config.files().items():
        tags = expected.get(field, ("routes", "additional"))
        if not Path(path).is_file():
            problems.append((f"sumo.{field}", f"no such file: {path}"))
            continue
        try:
            root = _xml_root(path)
        except ET.ParseError as exc:
            problems.append((f"sumo.{field}", f"{path}: not valid XML ({exc})"))
            continue
        if root.tag not in tags:
            problems.append((f"sumo.{field}", f"{path}: expected a <{tags[0]}> file, got <{root.tag}>"))
            continue
        roots[field] = root
    if problems:
        return problems
    vtypes = {
        t.get("id") for field, root in roots.items() if field.startswith("routes") for t in root.iter("vType")
    }
    if config.ego.vtype not in vtypes:
        problems.append(
            ("sumo.ego.vtype", f"vType {config.ego.vtype!r} is defined in none of the route files")
        )
    edge_root = roots["edges"] if "edges" in roots else roots["network"]
    edges = {e.get("id") for e in edge_root.iter("edge") if e.get("function") != "internal"}
    missing = [e for e in config.ego.route if e not in edges]
    if missing:
        problems.append(("sumo.ego.route", f"edges not in the network: {', '.join(missing)}"))
    return problems
