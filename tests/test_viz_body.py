"""Tests of the patient's body drawn around the exoskeleton: sized from the fitted model."""

import numpy as np
import pytest

from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import Anthropometry, load_exoskeleton
from exo_vsa.viz import body
from exo_vsa.viz.scene import RobotScene


@pytest.mark.parametrize("height", [1.55, 1.75, 1.95])
def test_stature_read_back_from_the_fitted_exoskeleton(height):
    """The exoskeleton fitted to a patient of height H gives back H from its upper arm."""
    exo = load_exoskeleton(anthropometry=Anthropometry(height=height))
    scene = RobotScene(exo.urdf_xml, hand_frame=exo.hand_frame)
    assert scene.is_arm_exoskeleton
    assert scene.stature() == pytest.approx(height, rel=2e-3)


def test_body_stands_on_the_floor_beside_the_right_shoulder():
    """Feet on the floor (-0.818 H), the head above the shoulder, the body medial (+y) of the
    right shoulder at the origin, the other shoulder a shoulder width away."""
    h = 1.75
    shapes = {s.name: s for s in body.body_shapes(h)}
    floor = body.floor_height(h)
    for leg in ("right_leg", "left_leg"):
        radius, length = shapes[leg].size
        assert shapes[leg].centre[2] - length / 2 == pytest.approx(floor)
    assert shapes["head"].centre[2] > 0.1
    assert shapes["left_shoulder"].centre[1] == pytest.approx(0.259 * h)
    torso = shapes["torso"]
    assert torso.centre[1] - torso.size[1] / 2 > 0.03  # clear of the right arm at y = 0
    assert shapes["floor"].centre[2] + shapes["floor"].size[2] / 2 == pytest.approx(floor)


def test_framing_points_leave_out_legs_and_floor():
    """The camera frames the head and the torso, not the feet."""
    points = body.framing_points(1.75)
    assert points[:, 2].min() > -0.818 * 1.75 / 2
    assert np.ptp(points[:, 2]) > 0.5


def test_bad_stature_is_refused():
    """A non-positive stature is a ParameterError."""
    with pytest.raises(ParameterError):
        body.body_shapes(0.0)
    with pytest.raises(ParameterError):
        body.stature_from_upper_arm(-1.0)
