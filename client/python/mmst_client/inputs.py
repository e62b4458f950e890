"""numpy in, protobuf out: histories and map patches with the service's conventions.

World frame: metres, headings in radians counter-clockwise from +x. A history is the agent's last
observed poses at the model's step (0.5 s), oldest first; the last one is t.
"""
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from ._proto.mmst.v1 import predictor_pb2 as pb


def history_from_array(track, agent_id: str = "agent", length_m: Optional[float] = None,
                       width_m: Optional[float] = None) -> "pb.AgentHistory":
    """An AgentHistory from an array [T, 4] of (t, x, y, heading), or [T, 5] with speed (m/s) last;
    optionally the vehicle's box (metres; absent: the server's default, 4.5 x 1.8)."""
    a = np.asarray(track, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] not in (4, 5):
        raise ValueError(f"a history must be an array [T, 4] of (t, x, y, heading) or [T, 5] with speed; "
                         f"got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError("a history needs at least one pose")
    h = pb.AgentHistory(agent_id=agent_id)
    if length_m is not None:
        h.length_m = float(length_m)
    if width_m is not None:
        h.width_m = float(width_m)
    for row in a:
        pose = h.poses.add(time_s=row[0], x=row[1], y=row[2], heading=row[3])
        if a.shape[1] == 5:
            pose.speed = row[4]
    return h


@dataclass
class RasterPatch:
    """Raster map patch: one 2-D uint8 array [rows, cols] per layer (non-zero: on the layer).

    As the proto's RasterPatch: pixel (row 0, col 0) is centred at `corner` (x, y, heading);
    columns run along the corner's heading, rows to its right, resolution_m metres per pixel. With
    heading 0 an array is an ordinary north-up image whose top-left pixel centre is at the corner.
    """
    layers: Dict[str, np.ndarray]
    resolution_m: float
    corner: Tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_proto(self) -> "pb.MapPatch":
        m = pb.MapPatch()
        r = m.raster
        r.resolution_m = float(self.resolution_m)
        r.corner.x, r.corner.y, r.corner.heading = (float(v) for v in self.corner)
        for name, image in self.layers.items():
            a = np.asarray(image)
            if a.ndim != 2:
                raise ValueError(f"raster layer '{name}' must be a 2-D array, got shape {a.shape}")
            if a.dtype != np.uint8:
                if a.size and (a.min() < 0 or a.max() > 255):
                    raise ValueError(f"raster layer '{name}' has values outside 0..255")
                a = a.astype(np.uint8)
            r.layers.add(name=name, rows=a.shape[0], cols=a.shape[1], data=np.ascontiguousarray(a).tobytes())
        return m


@dataclass
class Polygon:
    exterior: Sequence[Sequence[float]]          # [(x, y), ...], at least 3 points
    holes: Sequence[Sequence[Sequence[float]]] = ()


@dataclass
class Polyline:
    points: Sequence[Sequence[float]]  # [(x, y), ...], at least 2 points
    width_m: float


@dataclass
class VectorPatch:
    """Vector map patch: per layer name, its polygons and polylines in world coordinates."""
    layers: Dict[str, List[Union[Polygon, Polyline]]] = field(default_factory=dict)

    def to_proto(self) -> "pb.MapPatch":
        m = pb.MapPatch()
        v = m.vector
        v.SetInParent()  # an empty patch is still a vector patch
        for name, shapes in self.layers.items():
            layer = v.layers.add(name=name)
            for s in shapes:
                if isinstance(s, Polygon):
                    poly = layer.polygons.add()
                    _ring(poly.exterior, s.exterior)
                    for hole in s.holes:
                        _ring(poly.holes.add(), hole)
                elif isinstance(s, Polyline):
                    line = layer.polylines.add(width_m=float(s.width_m))
                    for x, y in np.asarray(s.points, dtype=np.float64).reshape(-1, 2):
                        line.points.add(x=x, y=y)
                else:
                    raise TypeError(f"layer '{name}': a shape must be a Polygon or a Polyline, got {type(s).__name__}")
        return m


def _ring(ring, points):
    for x, y in np.asarray(points, dtype=np.float64).reshape(-1, 2):
        ring.points.add(x=x, y=y)


MapLike = Union[RasterPatch, VectorPatch, "pb.MapPatch"]


def map_to_proto(patch: MapLike) -> "pb.MapPatch":
    if isinstance(patch, pb.MapPatch):
        return patch
    if isinstance(patch, (RasterPatch, VectorPatch)):
        return patch.to_proto()
    raise TypeError(f"map_patch must be a RasterPatch, a VectorPatch or an mmst.v1 MapPatch, got {type(patch).__name__}")


def histories_to_proto(histories, prefix: str = "agent") -> List["pb.AgentHistory"]:
    """A scene's histories (or neighbours): a dict {agent_id: array}, or a list of arrays /
    AgentHistory messages (a neighbour's box: build its AgentHistory with history_from_array)."""
    if histories is None:
        return []
    if isinstance(histories, dict):
        return [history_from_array(a, agent_id=str(k)) for k, a in histories.items()]
    out = []
    for i, h in enumerate(histories):
        out.append(h if isinstance(h, pb.AgentHistory) else history_from_array(h, agent_id=f"{prefix}-{i}"))
    return out
