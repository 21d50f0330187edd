"""One player of the façade game as a batched ``Problem`` (problems/base.py).

Player m (0-based index into ``scene.starts``; files and names call it uav m+1) searches
[x1, y1, z1, ..., xK, yK, zK] (D = 3K = 27) in the operational box; the rivals' K waypoints
are fixed. ``evaluate`` returns J_m (eq. 21) for a whole swarm; ``with_rivals`` returns a new
problem against other rival paths (the problem is frozen).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from uavbench.problems.base import as_swarm
from uavbench.problems.facade.cost import player_terms, total_cost
from uavbench.problems.facade.scene import FacadeScene

RIVAL_INITS = ("straight_line", "start")


@dataclass(frozen=True, eq=False)
class FacadePlayerProblem:
    scene: FacadeScene
    player: int                        # 0-based UAV index
    rivals: np.ndarray                 # (M-1, K, 3): the other UAVs' waypoints, UAV order
    name: str = field(default="", init=False)

    def __post_init__(self) -> None:
        m = self.scene.uavs
        if isinstance(self.player, bool) or not isinstance(self.player, int | np.integer) \
                or not 0 <= self.player < m:
            raise ValueError(f"facade.player: expected an integer in [0, {m - 1}], "
                             f"got {self.player!r}")
        rivals = np.array(self.rivals, dtype=np.float64)   # a private copy
        expected = (m - 1, self.scene.waypoints, 3)
        if rivals.shape != expected:
            raise ValueError(f"facade.rivals: expected the other UAVs' waypoints as an array of "
                             f"shape (M-1, K, 3) = {expected}, got {rivals.shape}")
        if not np.isfinite(rivals).all():
            raise ValueError("facade.rivals: every rival waypoint must be finite")
        rivals.setflags(write=False)
        object.__setattr__(self, "player", int(self.player))
        object.__setattr__(self, "rivals", rivals)
        object.__setattr__(self, "name", f"facade/uav{self.player + 1}")

    @property
    def dim(self) -> int:
        return self.scene.dim

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.scene.waypoint_bounds()

    def paths(self, X: np.ndarray) -> np.ndarray:
        """(N, K+2, 3) full paths: start, the K decoded waypoints, target."""
        X = as_swarm(X, self.dim, f"{self.name} X")
        n = X.shape[0]
        start = np.broadcast_to(self.scene.start_array[self.player], (n, 1, 3))
        target = np.broadcast_to(self.scene.target_array[self.player], (n, 1, 3))
        return np.concatenate([start, X.reshape(n, self.scene.waypoints, 3), target], axis=1)

    def terms(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return player_terms(self.scene, self.player, self.paths(X), self.rivals)

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        return total_cost(self.scene, self.terms(X))

    def decode(self, x: np.ndarray) -> np.ndarray:
        return self.paths(np.asarray(x, dtype=np.float64).reshape(1, -1))[0]

    def with_rivals(self, rivals: np.ndarray) -> FacadePlayerProblem:
        """The same player against other fixed rival waypoints (validated again)."""
        return replace(self, rivals=rivals)


def rival_waypoints(paths: np.ndarray, player: int) -> np.ndarray:
    """(M-1, K, 3): every UAV's waypoints but ``player``'s, from (M, K, 3) ``paths``."""
    return np.delete(np.asarray(paths, dtype=np.float64), player, axis=0)


def initial_paths(scene: FacadeScene, rival_init: str = "straight_line") -> np.ndarray:
    """(M, K, 3) temporary opponent strategies of §3.3 ("the current locations of the drones").

    ``straight_line``: each UAV's start-to-target line at K evenly spaced points (default);
    ``start``: each UAV hovering at its start, the literal "current location".
    """
    if rival_init not in RIVAL_INITS:
        raise ValueError(f"game.rival_init: expected one of {list(RIVAL_INITS)}, "
                         f"got {rival_init!r}")
    if rival_init == "start":
        return np.repeat(scene.start_array[:, None, :], scene.waypoints, axis=1)
    return np.stack([scene.straight_line(m) for m in range(scene.uavs)])


def make_player_problem(uav: int = 1, rival_init: str = "straight_line",
                        **scene_fields: object) -> FacadePlayerProblem:
    """Registry factory: UAV ``uav`` (1-based) against the rivals' initial paths."""
    scene = FacadeScene.from_config(scene_fields)
    if isinstance(uav, bool) or not isinstance(uav, int) or not 1 <= uav <= scene.uavs:
        raise ValueError(f"problem.facade.uav: expected an integer in [1, {scene.uavs}], "
                         f"got {uav!r}")
    rivals = rival_waypoints(initial_paths(scene, rival_init), uav - 1)
    return FacadePlayerProblem(scene, uav - 1, rivals)
