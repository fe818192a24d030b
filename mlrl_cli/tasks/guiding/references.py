"""Reference policies of the guiding task, the counterparts of the capture task's References 1
and 2 (paper, 4.1): they are not learners; they bound what the learners can reach.

    oracle  a herding controller that reads the simulator's true poses (never available to a
            learner) and picks one of the primitives A0 ... A7 per decision: the upper bound of
            what the primitives allow, as far as a hand-made controller finds it
    random  uniformly random primitives: the floor

How the oracle herds. While the guiding robot's body is within `guided.approach_radius` of the
guided robot's, the guided robot flees away from it, the flow turned by +flee_turn in the left
half of the field and -flee_turn in the right half (Fig. 4, right). To send it toward the cage,
the guiding robot must stand on the far side of the guided robot from the direction
`target - flee_turn` (the heading to the cage, turned back by the flee turn of the half the
guided robot is in), at angle psi* around it. Each decision, in this order:

1. the primitives steer by the camera's estimate of the guided robot, so if that estimate is
   off the true position by more than `estimate_tolerance`, search (A5); after `search_patience`
   searches in a row without a good estimate, move toward the old estimate (A1) instead, which
   gets the camera out from behind the cage;
2. farther than the flee distance plus `far_margin` from the guided robot: close in (A1);
3. off psi* by more than `align_tolerance`: within the flee distance plus `near_margin` and off
   by more than `turn_back` (pushing it away from the cage), back off (A4); otherwise go around
   it (A2 clockwise or A3 counter-clockwise, whichever is shorter);
4. aligned: push (A1).

The flee distance (centre to centre) is the reach plus the mean of a body's half length and
half width, (length + width) / 2 beyond the reach for two bodies. The oracle aims at the
cage's inner centre shifted `side_offset` toward the guided robot's half, so that it does not
cross the line x = c_x where the flee turn changes sign.
"""
from __future__ import annotations

import math
from mlrl_cli.tasks.guiding.config import OracleReference
from mlrl_cli.tasks.guiding.geometry import wrap

STAY, TOWARD, CLOCKWISE, COUNTER_CLOCKWISE, AWAY, SEARCH_GUIDED = range(6)


class Oracle:
    """The oracle of one trial's decisions: `act(env)` reads `env.world` (the true poses) and
    `env.estimates` (what the primitives will steer by)."""

    def __init__(self, cfg: OracleReference):
        self.cfg = cfg
        self.searches = 0

    def reset(self) -> None:
        self.searches = 0

    def act(self, env) -> int:
        cfg, task, w = self.cfg, env.task, env.world
        g, q = w.guided.pose, w.guiding.pose
        est = env.estimates.guided
        if est is None or math.hypot(est[0] - g.x, est[1] - g.y) > cfg.estimate_tolerance:
            self.searches += 1
            if est is not None and self.searches % cfg.search_patience == 0:
                return TOWARD
            return SEARCH_GUIDED
        self.searches = 0
        ar, cx = task.arena, task.centre[0]
        left = g.x < cx
        aim_x = cx - cfg.side_offset if left else cx + cfg.side_offset
        aim_y = ar.size - ar.cage_wall_thickness - ar.cage_inner / 2
        turn = task.guided.flee_turn if left else -task.guided.flee_turn
        psi_star = math.atan2(aim_y - g.y, aim_x - g.x) - turn + math.pi
        err = wrap(math.atan2(q.y - g.y, q.x - g.x) - psi_star)
        d = math.hypot(q.x - g.x, q.y - g.y)
        flee = task.guided.approach_radius + (task.robot.length + task.robot.width) / 2
        if d > flee + cfg.far_margin:
            return TOWARD
        if abs(err) <= cfg.align_tolerance:
            return TOWARD
        if abs(err) > cfg.turn_back and d < flee + cfg.near_margin:
            return AWAY
        return COUNTER_CLOCKWISE if err < 0 else CLOCKWISE
