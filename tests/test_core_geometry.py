import numpy as np
import pytest

from dslam.core.geometry import (
    inv,
    is_rigid,
    make_T,
    path_length,
    relative_errors,
    rot_z,
    se2_to_T,
    transform_points,
    yaw_of,
)


def test_inverse_composes_to_identity():
    T = make_T(rot_z(0.7), np.array([3.0, -2.0, 1.0]))
    assert np.allclose(inv(T) @ T, np.eye(4))
    stack = np.stack([T, inv(T)])
    assert np.allclose(inv(stack)[0], inv(T))


def test_transform_points_maps_frames():
    T_a_b = se2_to_T(1.0, 2.0, np.pi / 2)
    p_b = np.array([[1.0, 0.0, 0.0]])
    assert np.allclose(transform_points(T_a_b, p_b), [[1.0, 3.0, 0.0]])
    assert np.isclose(yaw_of(T_a_b), np.pi / 2)


def test_relative_errors_and_rigidity():
    A = se2_to_T(0, 0, 0)
    B = se2_to_T(3, 4, np.deg2rad(10))
    t, r = relative_errors(B, A)
    assert np.isclose(t, 5.0) and np.isclose(np.rad2deg(r), 10.0)
    assert is_rigid(B) and not is_rigid(np.diag([1, 1, 2, 1.0]))
    assert np.allclose(path_length(np.array([[0, 0, 0], [3, 4, 0], [3, 4, 1.0]])), [0, 5, 6])


@pytest.mark.parametrize("angle", [0.0, 1e-8, 1e-4, 0.1, 1.0, 3.0, np.pi - 1e-4])
def test_rotation_vector_is_scipys_at_every_angle(angle):
    from scipy.spatial.transform import Rotation

    from dslam.core.geometry import rotation_vector

    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    R = Rotation.from_rotvec(angle * axis).as_matrix()
    assert np.allclose(rotation_vector(R), angle * axis, atol=1e-7)


def test_a_transform_with_huge_entries_is_not_rigid_and_raises_no_warning():
    import warnings

    T = np.eye(4)
    T[0, 0] = 1e200  # a hostile message's entry: its square overflows
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not is_rigid(T)
