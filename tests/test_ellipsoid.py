"""Stiffness ellipsoid, tangent-plane section and V_f: analytic cases and invariances."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from fsw_plan.index.ellipsoid import (ellipsoid_axes, tangent_plane_basis, tangent_section,
                                      unit_normal)
from fsw_plan.index.small_linalg import symmetric_2x2_eigen
from fsw_plan.index.stiffness_index import VF_VARIANTS, stiffness_index

stiffness_values = st.floats(min_value=2e5, max_value=5e7)
unit_vectors = arrays(float, 3, elements=st.floats(-1, 1)).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: v / np.linalg.norm(v))
rotations = st.integers(0, 2 ** 32 - 1).map(lambda seed: Rotation.random(random_state=seed))


@st.composite
def k_fd_matrices(draw):
    """Symmetric positive-definite K_fd (N/m) with a condition number up to about 100."""
    values = np.array([draw(stiffness_values) for _ in range(3)])
    values = np.clip(values, values.max() / 100, None)
    rotation = draw(rotations).as_matrix()
    return rotation @ np.diag(values) @ rotation.T


@given(k=stiffness_values, normal=unit_vectors)
def test_isotropic_stiffness_gives_three_equal_lambdas(k, normal):
    section = tangent_section(k * np.eye(3), normal)
    np.testing.assert_allclose([section.lambda_t1, section.lambda_t2, section.lambda_t3], k,
                               rtol=1e-12)
    np.testing.assert_allclose(ellipsoid_axes(k * np.eye(3))[0], k, rtol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_diagonal_stiffness_with_the_normal_on_an_axis(axis):
    values = np.array([3.0e6, 1.0e6, 2.0e6])
    normal = np.eye(3)[axis]
    section = tangent_section(np.diag(values), normal)
    in_plane = np.delete(values, axis)
    assert section.lambda_t3 == pytest.approx(values[axis], rel=1e-12)
    assert section.lambda_t1 == pytest.approx(in_plane.max(), rel=1e-12)
    assert section.lambda_t2 == pytest.approx(in_plane.min(), rel=1e-12)
    major = np.eye(3)[np.flatnonzero(values == in_plane.max())[0]]
    assert abs(section.direction_t1 @ major) == pytest.approx(1, rel=1e-12)
    semi_axes, directions = ellipsoid_axes(np.diag(values))
    np.testing.assert_allclose(semi_axes, [3e6, 2e6, 1e6])
    np.testing.assert_allclose(np.abs(directions), np.eye(3)[:, [0, 2, 1]], atol=1e-12)


@settings(max_examples=200)
@given(k_fd=k_fd_matrices(), normal=unit_vectors, rotation=rotations)
def test_lambdas_and_vf_are_invariant_under_a_rotation_of_the_world(k_fd, normal, rotation):
    r = rotation.as_matrix()
    before = tangent_section(k_fd, normal)
    after = tangent_section(r @ k_fd @ r.T, r @ normal)
    for name in ("lambda_t1", "lambda_t2", "lambda_t3"):
        assert getattr(after, name) == pytest.approx(getattr(before, name), rel=1e-9)
    for variant in VF_VARIANTS:
        assert stiffness_index(after.lambda_t1, after.lambda_t3, variant) == pytest.approx(
            stiffness_index(before.lambda_t1, before.lambda_t3, variant), rel=1e-9)
    np.testing.assert_allclose(ellipsoid_axes(r @ k_fd @ r.T)[0], ellipsoid_axes(k_fd)[0],
                               rtol=1e-9)


@settings(max_examples=200)
@given(k_fd=k_fd_matrices(), normal=unit_vectors)
def test_section_axes_are_radii_of_the_ellipsoid_in_the_plane(k_fd, normal):
    section = tangent_section(k_fd, normal)
    semi_axes, _ = ellipsoid_axes(k_fd)
    metric = np.linalg.inv(k_fd.T @ k_fd)

    def radius(u):
        return 1 / np.sqrt(u @ metric @ u)

    assert section.lambda_t1 >= section.lambda_t2
    assert semi_axes[2] * (1 - 1e-9) <= section.lambda_t2
    assert section.lambda_t1 <= semi_axes[0] * (1 + 1e-9)
    assert semi_axes[2] * (1 - 1e-9) <= section.lambda_t3 <= semi_axes[0] * (1 + 1e-9)
    assert radius(section.direction_t1) == pytest.approx(section.lambda_t1, rel=1e-9)
    assert radius(section.direction_t2) == pytest.approx(section.lambda_t2, rel=1e-9)
    assert radius(normal) == pytest.approx(section.lambda_t3, rel=1e-9)
    frame = np.stack([section.direction_t1, section.direction_t2, normal])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-9)


def test_section_is_batched():
    k_fd = np.stack([np.diag([3e6, 1e6, 2e6]), 2e6 * np.eye(3)])
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    section = tangent_section(k_fd, normals)
    np.testing.assert_allclose(section.lambda_t3, [2e6, 2e6])
    assert section.direction_t1.shape == (2, 3)


def test_normal_must_not_be_zero():
    with pytest.raises(ValueError, match="non-zero"):
        unit_normal(np.zeros(3))
    np.testing.assert_allclose(unit_normal([0, 3, 4]), [0, 0.6, 0.8])


@given(normal=unit_vectors)
def test_tangent_plane_basis_is_orthonormal_and_normal_to_n(normal):
    basis = tangent_plane_basis(normal)
    np.testing.assert_allclose(basis.T @ basis, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(normal @ basis, 0, atol=1e-12)


@given(a=st.floats(-1e3, 1e3), b=st.floats(-1e3, 1e3), c=st.floats(-1e3, 1e3))
def test_symmetric_2x2_eigen_matches_lapack(a, b, c):
    matrix = np.array([[a, b], [b, c]])
    smaller, larger, angle = symmetric_2x2_eigen(matrix)
    np.testing.assert_allclose([smaller, larger], np.linalg.eigvalsh(matrix), atol=1e-9)
    vector = np.array([np.cos(angle), np.sin(angle)])
    np.testing.assert_allclose(matrix @ vector, larger * vector, atol=1e-8)
