"""Perception of the guiding task against ground truth, on scenes placed by hand.

Ground truth comes from geometry (projections of known world points) and from the camera's
label image (which object each pixel shows, independent of colours and thresholds).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mlrl_cli.tasks.guiding.camera import BODY, CAGE, LED_BACK, LED_FRONT, CameraModel
from mlrl_cli.tasks.guiding.config import GuidingTask
from mlrl_cli.tasks.guiding.geometry import wrap
from mlrl_cli.tasks.guiding.perception import Perception
from mlrl_cli.tasks.guiding.world import Pose, cage_outline

TASK = GuidingTask()
CAM = CameraModel(TASK)
PER = Perception(TASK)
LOOK_NORTH = (1.5, 0.5, math.pi / 2)     # from the south, the cage far ahead


def placed(cam, distance, bearing, heading):
    """The guided robot `distance` m from the camera, `bearing` rad left of its axis,
    heading `heading` rad relative to the axis (0: facing away)."""
    x, y, yaw = cam
    return Pose(x + distance * math.cos(yaw + bearing), y + distance * math.sin(yaw + bearing),
                wrap(yaw + heading))


def centroid_u(lab, label):
    _, xs = np.nonzero(lab == label)
    return xs.mean() + 0.5


SCENES = [(d, b, h) for d in (0.6, 0.8, 1.0) for b in (-0.5, 0.0, 0.5)
          for h in np.arange(-180, 180, 45)]


@pytest.mark.parametrize("distance,bearing,heading_deg", SCENES)
def test_guided_robot_weight_centre_and_direction(distance, bearing, heading_deg):
    heading = math.radians(heading_deg)
    g = placed(LOOK_NORTH, distance, bearing, heading)
    img, lab = CAM.render(*LOOK_NORTH, g, labels=True)
    q = PER(img)
    assert q.body is not None and q.led_front is not None and q.led_back is not None
    # weight centres within 2 px of the true ones (the label image's)
    assert abs(q.body.u - centroid_u(lab, BODY)) <= 2
    assert abs(q.led_front.u - centroid_u(lab, LED_FRONT)) <= 2
    assert abs(q.led_back.u - centroid_u(lab, LED_BACK)) <= 2
    # and the body's weight centre near the projection of the robot's centre
    u_centre, _, _ = CAM.project(*LOOK_NORTH, g.x, g.y, 0.0)
    assert abs(q.body.u - u_centre) <= 3
    # the front LED projects where it should
    o = TASK.leds.offset
    u_front, v_front, _ = CAM.project(*LOOK_NORTH, g.x + o * math.cos(g.angle),
                                      g.y + o * math.sin(g.angle), TASK.leds.height)
    assert abs(q.led_front.u - u_front) <= 2 and abs(q.led_front.v - v_front) <= 2
    # direction within 20 deg
    assert q.direction is not None
    assert abs(math.degrees(wrap(q.direction - heading))) <= 20
    obs = PER.observation(q, 0.0)
    assert obs[1] == pytest.approx(q.body.u / TASK.camera.width)
    assert obs[2] == pytest.approx((math.cos(q.direction) + 1) / 2)
    assert obs[3] == pytest.approx((math.sin(q.direction) + 1) / 2)
    assert np.all((obs[1:4] >= 0) & (obs[1:4] <= 1))


def test_direction_is_mostly_right_over_random_scenes():
    """Over random scenes 0.4-1.0 m away, 95 % of the directions are within 20 deg (the
    LEDs' rows resolve depth coarsely; beyond about 1.2 m the sign of cos theta gets unsure)."""
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(200):
        g = placed(LOOK_NORTH, rng.uniform(0.4, 1.0), rng.uniform(-0.6, 0.6), rng.uniform(-math.pi, math.pi))
        q = PER(CAM.render(*LOOK_NORTH, g))
        assert q.direction is not None
        errors.append(abs(math.degrees(wrap(q.direction - wrap(g.angle - LOOK_NORTH[2])))))
    assert np.mean(np.array(errors) <= 20) >= 0.95
    assert np.median(errors) <= 5


def cage_truth(cam):
    """Columns of the cage's vertical edges (outline vertices) in view: the outermost two."""
    us = [CAM.project(*cam, x, y, 0.0)[0] for x, y in cage_outline(TASK)]
    us = [u for u in us if u == u]
    return min(us), max(us)


FAR_AWAY = Pose(0.3, 0.3, 0.0)    # the guided robot parked out of the way


@pytest.mark.parametrize("cam", [(1.5, 0.8, math.pi / 2), (0.8, 1.2, 1.0), (2.4, 1.4, 2.2),
                                 (1.5, 1.5, math.pi / 2), (0.6, 2.0, 0.5), (2.5, 2.2, 2.6)])
def test_cage_weight_centre_and_corners(cam):
    img, lab = CAM.render(*cam, FAR_AWAY, labels=True)
    q = PER(img)
    left, right = cage_truth(cam)
    assert 0 < left and right < TASK.camera.width          # the scene shows the whole cage
    assert q.cage is not None and abs(q.cage.u - centroid_u(lab, CAGE)) <= 2
    assert q.corner_left is not None and abs(q.corner_left - left) <= 3
    assert q.corner_right is not None and abs(q.corner_right - right) <= 3
    obs = PER.observation(q, 0.0)
    W = TASK.camera.width
    np.testing.assert_allclose(obs[4:], [q.cage.u / W, q.corner_left / W, q.corner_right / W])
    assert obs[1] == -1 and obs[2] == -1 and obs[3] == -1     # no guided robot in view


def test_a_corner_out_of_view_is_not_detected():
    # looking east-north-east past the cage: its left part is beyond the image's left border,
    # though another vertical edge of it (the near wall's end) is in view
    cam = (0.9, 1.9, 0.2)
    left, right = cage_truth(cam)
    assert left < 0 < right < TASK.camera.width
    img = CAM.render(*cam, FAR_AWAY)
    q = PER(img)
    assert q.cage is not None and q.cage.u_min == 0            # the cage runs off the image
    assert q.corner_left is None
    assert q.corner_right is not None and abs(q.corner_right - right) <= 3
    obs = PER.observation(q, 0.0)
    assert obs[5] == -1 and 0 <= obs[6] <= 1


def test_nothing_in_view_gives_minus_one():
    # looking at the south wall from the middle, the guided robot behind the camera
    q = PER(CAM.render(1.5, 1.5, -math.pi / 2, Pose(1.5, 2.0, 0.0)))
    assert q.body is None and q.cage is None and q.direction is None
    obs = PER.observation(q, 0.5)
    assert obs[0] == pytest.approx(0.5 / TASK.camera.neck_max)
    np.testing.assert_array_equal(obs[1:], -1.0)


def test_guided_robot_hidden_behind_the_cage_is_not_detected():
    # camera east of the cage looking west along it, the guided robot inside the cage: the
    # cage's walls are taller than the camera, so it is fully hidden
    inner = cage_outline(TASK)
    x_in = (inner[2, 0] + inner[4, 0]) / 2
    y_in = (inner[2, 1] + inner[3, 1]) / 2
    g = Pose(x_in, y_in, 0.3)
    cam = (2.6, y_in, math.pi)
    img, lab = CAM.render(*cam, g, labels=True)
    assert not (lab == BODY).any()
    q = PER(img)
    assert q.body is None and q.direction is None and q.cage is not None
    assert PER.observation(q, 0.0)[1] == -1
    # seen through the open side, the same robot is there and inside the cage's extent
    q2 = PER(CAM.render(x_in, 1.2, math.pi / 2, g))
    assert q2.body is not None and q2.inside() and q2.overlap()


def test_robot_in_front_of_the_cage_overlaps_and_is_not_a_corner():
    cam = (1.5, 1.0, math.pi / 2)
    g = placed(cam, 0.7, 0.0, math.pi / 2)
    q = PER(CAM.render(*cam, g))
    left, right = cage_truth(cam)
    assert q.overlap()
    assert abs(q.corner_left - left) <= 3 and abs(q.corner_right - right) <= 3


@pytest.mark.parametrize("heading,expected", [(0.0, 0.0), (math.pi, math.pi)])
def test_one_led_hidden_behind_the_other_gives_along_the_view(heading, expected):
    # straight ahead and aligned with the view: the near LED covers the far one
    g = placed(LOOK_NORTH, 1.4, 0.0, heading)
    img, lab = CAM.render(*LOOK_NORTH, g, labels=True)
    q = PER(img)
    hidden = LED_FRONT if heading == 0.0 else LED_BACK
    if (lab == hidden).any():           # the far LED peeks over the near one
        assert q.led_front is not None and q.led_back is not None
    assert q.direction is not None and abs(wrap(q.direction - expected)) <= math.radians(20)


def test_a_lone_led_counts_only_in_the_middle_of_the_body():
    from mlrl_cli.tasks.guiding.perception import Blob

    body = Blob(u=60.0, v=20.0, area=40, u_min=55, u_max=65, v_max=24)
    led = lambda u: Blob(u=u, v=16.0, area=2, u_min=u - 1, u_max=u + 1, v_max=17)  # noqa: E731
    assert PER.direction(led(60.5), None, body) == math.pi      # front LED toward the camera
    assert PER.direction(None, led(59.5), body) == 0.0          # back LED: facing away
    assert PER.direction(led(64.0), None, body) is None          # the other LED hidden elsewhere
    assert PER.direction(led(60.0), None, None) is None
    # the body runs out of the image's bottom: the near LED may be below it, not hidden
    cut = Blob(u=60.0, v=25.0, area=80, u_min=55, u_max=65, v_max=TASK.camera.image_height)
    assert PER.direction(led(60.5), None, cut) is None


def test_close_behind_the_guided_robot_its_near_led_is_below_the_image():
    """The guiding robot right behind the guided robot (as when it pushes it): only the front
    LED is in the image; that must not read as 'facing the camera'."""
    g = Pose(1.2, 1.5, math.pi / 2)
    cam = (1.2, 1.5 - 2 * 0.125 - 0.12 + TASK.camera.head_offset, math.pi / 2)
    img, lab = CAM.render(*cam, g, labels=True)
    assert (lab == LED_FRONT).any() and not (lab == LED_BACK).any()
    q = PER(img)
    assert q.direction is None or abs(wrap(q.direction)) <= math.radians(20)


def test_primitives_locate_the_guided_robot_from_the_image_alone():
    """The world estimate the primitives steer by (from the LEDs' rows and the weight
    centre's column) is within 12 cm of the truth from 0.3 to 1.5 m away."""
    from mlrl_cli.tasks.guiding.primitives import Estimates, update_estimates

    rng = np.random.default_rng(1)
    for _ in range(100):
        cam = (1.5, 0.5, math.pi / 2 + rng.uniform(-0.3, 0.3))
        g = placed(cam, rng.uniform(0.3, 1.5), rng.uniform(-0.8, 0.8), rng.uniform(-math.pi, math.pi))
        est = Estimates()
        update_estimates(TASK, est, PER(CAM.render(*cam, g)), cam, cam[2])
        assert est.guided is not None
        assert math.hypot(est.guided[0] - g.x, est.guided[1] - g.y) <= 0.12
        assert est.cage is not None and est.cage[1] > 2.2         # the cage is ahead, north
