"""tmpd: tangle-free path planning for tethered robots.

The Python face of the Rust crates behind the ``tmpd`` command line (no second implementation):
scenes, fractional winding numbers, the exact homotopy class and the taut tether, every planner
of the registry (Topo-VG, Topo-A*, Topo-RRT, MPD, TMPD, RRTConnect) on the shipped diffusion
model, and the simulated cable. Points are numpy arrays of shape ``(n, 2)``, float64.

>>> import tmpd
>>> scene = tmpd.Scene.random(seed=1)
>>> anchor, goals = tmpd.sample_trial(scene, seed=1)
>>> r = tmpd.plan(scene, anchor, goals[0], planner="topo-vg")
>>> r.path.shape[1], r.tangle_free
(2, True)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _tmpd

__all__ = [
    "Scene",
    "HomotopyKey",
    "TetherState",
    "Planner",
    "PlanResult",
    "TmpdError",
    "InvalidInput",
    "PlanningFailed",
    "winding",
    "taut_tether",
    "homotopy_key",
    "energy",
    "topo",
    "plan",
    "planners",
    "sample_trial",
    "simulate_cable",
    "DEFAULT_THRESHOLD",
]

#: The paper's tangle threshold ``W_th``.
DEFAULT_THRESHOLD = 0.95

PointsLike = Union[np.ndarray, Sequence[Sequence[float]]]
PointLike = Union[Tuple[float, float], Sequence[float], np.ndarray]


class TmpdError(Exception):
    """Every error tmpd raises."""


class InvalidInput(TmpdError, ValueError):
    """Bad input: a scene, points, a query or a setting the planners cannot use."""


class PlanningFailed(TmpdError):
    """The planner returned no path.

    ``cause`` names why (``"timeout"``, ``"search_exhausted"``, ``"trees_exhausted"``,
    ``"no_free_sample"``, ``"tether_too_long"``) and the cause's fields are attributes too
    (e.g. ``batches`` and ``samples`` for ``no_free_sample``, ``best`` for ``timeout``).
    """

    def __init__(self, message: str, cause: str, fields: Dict[str, Any]):
        super().__init__(message)
        self.cause = cause
        self.fields = fields
        for k, v in fields.items():
            setattr(self, k, v)


def _raise(e: Exception) -> None:
    kind, message, fields = e.args
    fields = json.loads(fields)
    if kind == "invalid_input":
        raise InvalidInput(message) from None
    if kind == "planning_failed":
        cause = fields.pop("cause")
        if fields.get("best") is not None:
            fields["best"] = np.asarray(fields["best"], dtype=np.float64).reshape(-1, 2)
        raise PlanningFailed(message, cause, fields) from None
    raise TmpdError(message) from None


def _native(f, *args):
    try:
        return f(*args)
    except _tmpd.NativeError as e:
        _raise(e)


def _bytes(points: PointsLike, name: str = "points") -> bytes:
    a = np.asarray(points, dtype="<f8")
    if a.ndim != 2 or a.shape[1] != 2:
        raise InvalidInput(f"{name}: expected an array of shape (n, 2), got shape {a.shape}")
    return np.ascontiguousarray(a).tobytes()


def _array(b: bytes) -> np.ndarray:
    return np.frombuffer(b, dtype="<f8").reshape(-1, 2).copy()


def _point(p: PointLike, name: str) -> Tuple[float, float]:
    a = np.asarray(p, dtype=np.float64).reshape(-1)
    if a.shape != (2,):
        raise InvalidInput(f"{name}: expected a point (x, y), got shape {np.asarray(p).shape}")
    return float(a[0]), float(a[1])


class Scene:
    """A bounded 2D workspace of circles and boxes (the scene JSON of ``tmpd``)."""

    __slots__ = ("_s",)

    def __init__(self, native: Any):
        self._s = native

    @staticmethod
    def from_json(source: Union[str, os.PathLike]) -> "Scene":
        """A scene from a scene file, or from scene JSON text (a string that starts with ``{``).

        Validation and error texts are the command line's: they name the file and the field.
        """
        if isinstance(source, str) and source.lstrip().startswith("{"):
            return Scene(_native(_tmpd.Scene.from_json_text, source))
        return Scene(_native(_tmpd.Scene.from_file, os.fspath(source)))

    @staticmethod
    def random(seed: int, map: str = "dense2d") -> "Scene":
        """The random benchmark scene ``tmpd scene --seed SEED --map MAP`` prints."""
        return Scene(_native(_tmpd.Scene.random, int(seed), map))

    def to_json(self) -> str:
        """The scene as scene JSON text."""
        return self._s.to_json()

    @property
    def bounds(self) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """``((xmin, ymin), (xmax, ymax))``."""
        b = json.loads(self._s.to_json())["bounds"]
        return (tuple(b["min"]), tuple(b["max"]))  # type: ignore[return-value]

    @property
    def obstacles(self) -> List[Dict[str, Any]]:
        """The obstacles as dicts, scene order (``{"type": "circle", "center", "radius"}`` or
        ``{"type": "box", "center", "half_extents"}``)."""
        return json.loads(self._s.to_json())["obstacles"]

    def is_free(self, point: PointLike, robot_radius: float = 0.0) -> bool:
        """Whether a robot of ``robot_radius`` at ``point`` is inside the bounds and clear."""
        x, y = _point(point, "point")
        return self._s.point_is_free(x, y, float(robot_radius))

    def __len__(self) -> int:
        return self._s.num_obstacles()

    def __repr__(self) -> str:
        return f"Scene({len(self)} obstacles)"


class HomotopyKey:
    """The exact homotopy class of a path from its anchor: hashable, comparable with ``==``."""

    __slots__ = ("_k",)

    def __init__(self, native: Any):
        self._k = native

    def __eq__(self, other: object) -> bool:
        return isinstance(other, HomotopyKey) and self._k == other._k

    def __hash__(self) -> int:
        return hash(self._k)

    def __repr__(self) -> str:
        return repr(self._k)


def winding(scene: Scene, points: PointsLike) -> np.ndarray:
    """The fractional winding number (paper Eq. 1) of the polyline about each obstacle's
    centre, scene order: shape ``(len(scene),)``."""
    return np.asarray(_native(_tmpd.winding, scene._s, _bytes(points)), dtype=np.float64)


def taut_tether(scene: Scene, points: PointsLike) -> np.ndarray:
    """The taut tether of a path from its anchor (its first point): the shortest path with the
    same ends in the same homotopy class, bends on the obstacles."""
    return _array(_native(_tmpd.taut_tether, scene._s, _bytes(points)))


def homotopy_key(scene: Scene, points: PointsLike) -> HomotopyKey:
    """The exact homotopy class of a path from its first point."""
    return HomotopyKey(_native(_tmpd.homotopy_key, scene._s, _bytes(points)))


def energy(scene: Scene, points: PointsLike) -> float:
    """The topological energy ``J_topo = Σ |W_i|²`` of a path (the paper's Φ(x) = x²)."""
    return float(np.sum(winding(scene, points) ** 2))


def topo(scene: Scene, points: PointsLike, threshold: float = DEFAULT_THRESHOLD) -> Dict[str, Any]:
    """What ``tmpd topo`` prints for the path: ``winding``, ``taut`` (an array), ``taut_length``,
    ``taut_winding``, ``max_abs_winding``, ``tangled``, ``energy``, ``path_length``."""
    r = json.loads(_native(_tmpd.topo, scene._s, _bytes(points), float(threshold)))
    r["taut"] = np.asarray(r["taut"], dtype=np.float64).reshape(-1, 2)
    return r


class TetherState:
    """A tether anchored at ``anchor``: its executed history, exact class, winding vector and
    taut tether, updated incrementally as the robot moves (``append``)."""

    __slots__ = ("_t", "scene")

    def __init__(self, scene: Scene, anchor: PointLike):
        self.scene = scene
        self._t = _native(_tmpd.TetherState, scene._s, *_point(anchor, "anchor"))

    @staticmethod
    def from_path(scene: Scene, history: PointsLike) -> "TetherState":
        """The tether after the robot executed ``history`` from its first point (the anchor)."""
        t = TetherState.__new__(TetherState)
        t.scene = scene
        t._t = _native(_tmpd.TetherState.from_path, scene._s, _bytes(history, "tether"))
        return t

    def append(self, points: PointsLike) -> None:
        """The robot moves on through ``points`` (a first point equal to its position is skipped);
        on error the state is unchanged."""
        _native(self._t.append, _bytes(points))

    def taut(self) -> np.ndarray:
        """The taut tether, anchor to robot."""
        return _array(self._t.taut())

    def history(self) -> np.ndarray:
        """The executed history, anchor first."""
        return _array(self._t.history())

    def winding(self) -> np.ndarray:
        """The winding vector of the history (equal to the taut tether's)."""
        return np.asarray(self._t.winding(), dtype=np.float64)

    def length(self) -> float:
        """Length of the taut tether."""
        return self._t.length()

    def max_taut_length_along(self, points: PointsLike) -> float:
        """The longest the taut tether would get while the robot follows ``points``."""
        return _native(self._t.max_taut_length_along, _bytes(points))

    def max_abs_winding(self) -> float:
        """``max_i |W_i|`` of the tether."""
        return self._t.max_abs_winding()

    def is_tangled(self, threshold: float = DEFAULT_THRESHOLD) -> bool:
        """Whether the tether winds ``≥ threshold`` around some obstacle."""
        return self._t.is_tangled(float(threshold))

    def wrap_angles(self) -> np.ndarray:
        """The angle (radians) the taut tether turns on each obstacle while in contact with it,
        in scene order (``tmpd topo --mu``'s ``wrap_angles``)."""
        return np.asarray(self._t.wrap_angles(), dtype=np.float64)

    def capstan_ratio(self, mu: float = 0.3) -> float:
        """``e^{μθ}``, θ the total wrap angle: by the capstan equation, the tension the robot
        pulls with to slide a tether held at tension 1 at the anchor."""
        return _native(self._t.capstan_ratio, float(mu))

    def homotopy_key(self) -> HomotopyKey:
        """The exact homotopy class of the history."""
        return HomotopyKey(self._t.homotopy_key())

    @property
    def anchor(self) -> Tuple[float, float]:
        return self._t.anchor()

    @property
    def end(self) -> Tuple[float, float]:
        """The robot's position."""
        return self._t.end()

    def copy(self) -> "TetherState":
        """An independent copy (try a path without committing it)."""
        t = TetherState.__new__(TetherState)
        t.scene = self.scene
        t._t = self._t.copy()
        return t

    def __repr__(self) -> str:
        return f"TetherState(anchor={self.anchor}, end={self.end}, length={self.length():.4f})"


@dataclass
class PlanResult:
    """A planned path and what it does to the tether (``tmpd plan``'s JSON)."""

    planner: str
    #: ``(n, 2)``, start to goal.
    path: np.ndarray
    time_s: float
    #: The taut tether of tether ∪ path is below the threshold.
    tangle_free: bool
    max_abs_winding: float
    #: Tether ∪ every prefix of the path stays below the threshold.
    tangle_free_along: bool
    max_abs_winding_along: float
    #: Length of the taut tether after the path.
    taut_length: float
    #: The longest the taut tether gets along the path.
    max_taut_length_along: float
    #: What the planner did (``iterations``, ``batches``, ``classes``, ...).
    stats: Dict[str, Any] = field(default_factory=dict)
    #: Under a tether length budget: whether the tether stayed within it.
    within_tether_length: Optional[bool] = None
    #: Under a capstan veto (``capstan={"mu": 0.3, "max_ratio": 5.0}``): e^{μθ} of the taut
    #: tether after the path, its largest value at the path's vertices, and whether that stayed
    #: below ``max_ratio`` (the tether slides all along).
    capstan_ratio: Optional[float] = None
    max_capstan_ratio_along: Optional[float] = None
    slides: Optional[bool] = None


def _config_json(config: Dict[str, Any]) -> str:
    return json.dumps(config, allow_nan=False)


class Planner:
    """A planner of the registry with its settings, kept between queries (with its caches: a
    loop of queries on one scene builds Topo-VG's tangent graph once).

    ``config`` sets any of the planner's settings by name (``tmpd plan --config``; e.g.
    ``sampler={"samples": 100}`` for TMPD, ``tether_length=2.0`` for Topo-VG). ``model``: a
    ``model.safetensors`` from ``tmpd train`` for MPD and TMPD (default: the shipped model).
    ``fast_kernels``: their network on the fast convolutions (Winograd + direct SIMD kernels,
    ``tmpd plan --fast-kernels``): faster, with results that differ at the float level.
    """

    __slots__ = ("_p",)

    def __init__(
        self,
        name: str = "tmpd",
        model: Optional[Union[str, os.PathLike]] = None,
        fast_kernels: bool = False,
        **config: Any,
    ):
        try:
            cfg = _config_json(config)
        except (TypeError, ValueError) as e:
            raise InvalidInput(f"planner settings: {e}") from None
        m = None if model is None else os.fspath(model)
        self._p = _native(_tmpd.Planner, name, cfg, m, bool(fast_kernels))

    @property
    def name(self) -> str:
        return self._p.name()

    @property
    def settings(self) -> Dict[str, Any]:
        """Its effective settings (defaults included)."""
        return json.loads(self._p.settings())

    def plan(
        self,
        scene: Scene,
        start: PointLike,
        goal: PointLike,
        tether: Optional[Union[TetherState, PointsLike]] = None,
        robot_radius: float = 0.05,
        seed: int = 0,
        timeout: float = 30.0,
    ) -> PlanResult:
        """Plans from ``start`` to ``goal``. ``tether``: the executed history as an ``(n, 2)``
        array from the anchor to ``start``, or a :class:`TetherState`; ``None``: anchored at the
        start. The GIL is released while it plans."""
        t = None
        if isinstance(tether, TetherState):
            t = tether._t
        elif tether is not None:
            t = TetherState.from_path(scene, tether)._t
        s, g = _point(start, "start"), _point(goal, "goal")
        report, path = _native(self._p.plan, scene._s, s, g, t, float(robot_radius), int(seed), float(timeout))
        r = json.loads(report)
        r["path"] = _array(path)
        return PlanResult(**r)

    def __repr__(self) -> str:
        return f"Planner({self.name!r})"


def plan(
    scene: Scene,
    start: PointLike,
    goal: PointLike,
    planner: str = "tmpd",
    tether: Optional[Union[TetherState, PointsLike]] = None,
    robot_radius: float = 0.05,
    seed: int = 0,
    timeout: float = 30.0,
    model: Optional[Union[str, os.PathLike]] = None,
    fast_kernels: bool = False,
    **config: Any,
) -> PlanResult:
    """One planning query with any planner of the registry (:func:`planners`), as ``tmpd plan``.

    ``config``: the planner's settings by name, e.g. ``veto="along"``, ``tether_length=2.0``,
    ``capstan={"mu": 0.3, "max_ratio": 5.0}`` (the snag veto; topo-vg, topo-astar, topo-rrt; TMPD's
    are under ``backend``), ``candidates="diffusion+topo-vg"`` (tmpd). Raises :class:`InvalidInput` for bad input and :class:`PlanningFailed` when no path
    comes back. For many queries, build one :class:`Planner` and call its ``plan``.
    """
    return Planner(planner, model=model, fast_kernels=fast_kernels, **config).plan(
        scene, start, goal, tether, robot_radius, seed, timeout
    )


def sample_trial(scene: Scene, seed: int = 0, waypoints: int = 5) -> Tuple[np.ndarray, np.ndarray]:
    """A lifelong trial on ``scene`` as ``tmpd bench`` samples them: the anchor (shape ``(2,)``)
    and ``waypoints`` goals (shape ``(waypoints, 2)``), each reachable by the robot, spread out."""
    pts = _array(_native(_tmpd.sample_trial, scene._s, int(seed), int(waypoints)))
    return pts[0], pts[1:]


def planners() -> List[str]:
    """The names of the registry's planners."""
    return list(_tmpd.planners())


def simulate_cable(scene: Scene, path: PointsLike, **cable_config: Any) -> Dict[str, Any]:
    """Drags a simulated cable (XPBD) along an executed ``path`` (anchor first), lets it settle
    and checks it against the tether model: ``tmpd tether-sim``'s report (``agrees``,
    ``hausdorff``, ``settled``, ``cable`` as an ``(n, 2)`` array, ...). ``cable_config``: any
    ``CableConfig`` field (``particles``, ``speed``, ...). The GIL is released while it runs."""
    try:
        cfg = _config_json(cable_config)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"cable config: {e}") from None
    r = json.loads(_native(_tmpd.simulate_cable, scene._s, _bytes(path, "path"), cfg))
    r["cable"] = np.asarray(r["cable"], dtype=np.float64).reshape(-1, 2)
    return r
