"""Surface facets of MuJoCo geoms (sandfish/granular/facets.py) and the 3D RFT stress on them
(sandfish/granular/rft3d.py: Li, Zhang & Goldman 2013 Fourier alphas, Treers et al. 2021
decomposition), against closed-form areas and volumes and the written-out formulas."""

import math

import mujoco
import numpy as np
import pytest
from scipy.special import ellipeinc, ellipkinc

from sandfish.granular.facets import Facets, geom_facets
from sandfish.granular.rft3d import (
    GENERIC,
    Rft3dMedium,
    RftCoefficients,
    alpha,
    attack_and_intrusion_angles,
    facet_forces,
    facet_stress,
    rigid_point_velocity,
)

PI = math.pi
ZETA = 2.0e5  # N/m^3: any positive scale; every expected value below is proportional to it

# Li 2013's generic coefficients as the brief quotes them, written out once more here so that
# the formula tests do not go through the module's tables.
A00, A10, B11, B01, B_11 = 0.206, 0.169, 0.212, 0.358, 0.055
C11, C01, C_11, D10 = -0.124, 0.253, 0.007, 0.088


def alpha_z_written(beta, gamma):
    return (A00 + A10 * np.cos(2 * beta) + B11 * np.sin(2 * beta + gamma)
            + B01 * np.sin(gamma) + B_11 * np.sin(-2 * beta + gamma))


def alpha_x_written(beta, gamma):
    return (C11 * np.cos(2 * beta + gamma) + C01 * np.cos(gamma)
            + C_11 * np.cos(-2 * beta + gamma) + D10 * np.sin(2 * beta))


PRIMITIVES_XML = """
<mujoco><asset>
  <mesh name="boxmesh" vertex="0 0 0  2 0 0  0 1 0  2 1 0  0 0 0.5  2 0 0.5  0 1 0.5  2 1 0.5"/>
  <mesh name="open" vertex="0 0 0  1 0 0  0 1 0  0 0 1" face="0 2 1  0 1 3  0 3 2"
        inertia="shell"/>
  <hfield name="hf" nrow="2" ncol="2" size="1 1 0.1 0.1"/>
</asset><worldbody>
  <geom name="box" type="box" size="0.3 0.2 0.1"/>
  <geom name="sphere" type="sphere" size="0.25"/>
  <geom name="capsule" type="capsule" size="0.1 0.3"/>
  <geom name="cylinder" type="cylinder" size="0.1 0.3"/>
  <geom name="ellipsoid" type="ellipsoid" size="0.3 0.2 0.1"/>
  <geom name="plane" type="plane" size="1 1 0.1"/>
  <geom name="hfield" type="hfield" hfield="hf"/>
  <body name="meshbody" pos="1 2 3" euler="10 20 30">
    <geom name="mesh" type="mesh" mesh="boxmesh" pos="0.1 0.2 0.3" euler="5 0 15"/>
  </body>
  <body name="openbody"><geom name="openmesh" type="mesh" mesh="open"/></body>
</worldbody></mujoco>
"""


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(PRIMITIVES_XML)


def gid(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def ellipsoid_area(a, b, c):
    """Legendre's closed form, a >= b >= c (incomplete elliptic integrals F, E)."""
    a, b, c = sorted((a, b, c), reverse=True)
    phi = math.acos(c / a)
    k2 = a * a * (b * b - c * c) / (b * b * (a * a - c * c))
    return 2 * PI * c * c + 2 * PI * a * b / math.sin(phi) * (
        ellipeinc(phi, k2) * math.sin(phi) ** 2 + ellipkinc(phi, k2) * math.cos(phi) ** 2)


EXACT_AREAS = {
    "box": 8 * (0.3 * 0.2 + 0.2 * 0.1 + 0.1 * 0.3),
    "sphere": 4 * PI * 0.25**2,
    "cylinder": 2 * PI * 0.1 * (2 * 0.3) + 2 * PI * 0.1**2,
    "capsule": 2 * PI * 0.1 * (2 * 0.3) + 4 * PI * 0.1**2,
}
VOLUMES = {
    "box": 8 * 0.3 * 0.2 * 0.1,
    "sphere": 4 / 3 * PI * 0.25**3,
    "cylinder": PI * 0.1**2 * 0.6,
    "capsule": PI * 0.1**2 * 0.6 + 4 / 3 * PI * 0.1**3,
    "ellipsoid": 4 / 3 * PI * 0.3 * 0.2 * 0.1,
}


@pytest.mark.parametrize("name", sorted(EXACT_AREAS))
@pytest.mark.parametrize("resolution", [2, 8, 32])
def test_area_sums_exact_for_flat_cylindrical_and_zonal_cells(model, name, resolution):
    # box and cylinder cells are flat or cylindrical with exact areas, sphere and capsule cells
    # use the exact zonal area r^2 (cos t1 - cos t2) dphi: the sums are exact to round-off
    # (measured |rel| <= 2.3e-16 at resolutions 2..64).
    facets = geom_facets(model, gid(model, name), resolution)
    assert facets.total_area == pytest.approx(EXACT_AREAS[name], rel=1e-12)


def test_ellipsoid_area_converges_as_n_to_minus_2():
    # Midpoint rule of the area element on a 0.3 x 0.2 x 0.1 m ellipsoid. Measured relative
    # errors vs Legendre's closed form: N=4 +4.70e-2, 8 +1.01e-2, 16 +2.49e-3, 32 +6.20e-4,
    # 64 +1.55e-4 (about 0.64 / N^2); bound 0.8 / N^2 and the ratio per doubling in [3.5, 4.5].
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="ellipsoid" size="0.3 0.2 0.1"/></worldbody></mujoco>')
    exact = ellipsoid_area(0.3, 0.2, 0.1)
    # Knud Thomsen's approximation (p = 1.6075, <= 1.061 % off) checks the closed form itself
    p = 1.6075
    thomsen = 4 * PI * (((0.3 * 0.2) ** p + (0.2 * 0.1) ** p + (0.1 * 0.3) ** p) / 3) ** (1 / p)
    assert exact == pytest.approx(thomsen, rel=0.0107)
    errors = {}
    for n in (4, 8, 16, 32):
        errors[n] = geom_facets(model, 0, n).total_area / exact - 1.0
        assert 0.0 < errors[n] < 0.8 / n**2
    for n in (8, 16):
        assert 3.5 < errors[n] / errors[2 * n] < 4.5


@pytest.mark.parametrize("name", sorted(VOLUMES))
def test_normals_unit_outward_closed_and_enclose_the_volume(model, name):
    facets = geom_facets(model, gid(model, name), 16)
    np.testing.assert_allclose(np.linalg.norm(facets.normal, axis=1), 1.0, atol=1e-14)
    assert np.all(np.einsum("ij,ij->i", facets.centroid, facets.normal) > 0.0)  # convex, at 0
    # closed surface: sum n dA = 0
    scale = facets.total_area
    assert np.abs((facets.normal * facets.area[:, None]).sum(0)).max() < 1e-14 * scale
    # divergence theorem: V = (1/3) sum (c . n) A. Measured at N=16: box, sphere, cylinder
    # exact to 2.3e-16; capsule +3.3e-4 and ellipsoid +1.6e-3 (both O(N^-2)).
    volume = (np.einsum("ij,ij->i", facets.centroid, facets.normal) * facets.area).sum() / 3
    assert volume == pytest.approx(VOLUMES[name], rel=2e-3)


def test_mesh_vertices_are_in_the_geom_frame_and_a_box_mesh_is_the_box(model):
    geom = gid(model, "mesh")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mesh_id = model.geom_dataid[geom]
    adr, num = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    stored = np.array(model.mesh_vert[adr:adr + num], dtype=float)
    world_stored = data.geom_xpos[geom] + stored @ data.geom_xmat[geom].reshape(3, 3).T
    # the MJCF vertices through the body pose and the geom's own MJCF pos/euler
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "meshbody")
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.radians([5.0, 0.0, 15.0]), "xyz")
    geom_rot = np.zeros(9)
    mujoco.mju_quat2Mat(geom_rot, quat)
    mjcf = np.array([[x, y, z] for z in (0, 0.5) for y in (0, 1) for x in (0, 2)], dtype=float)
    in_body = np.array([0.1, 0.2, 0.3]) + mjcf @ geom_rot.reshape(3, 3).T
    world_mjcf = data.xpos[body] + in_body @ data.xmat[body].reshape(3, 3).T
    key = np.lexsort(np.round(world_stored, 9).T)
    key_mjcf = np.lexsort(np.round(world_mjcf, 9).T)
    np.testing.assert_allclose(world_stored[key], world_mjcf[key_mjcf], atol=1e-12)
    # the mesh's facets equal a 2 x 1 x 0.5 box's: area per face direction and total (the
    # compiler turns a mesh to its principal axes, so the face directions are compared as sets)
    facets = geom_facets(model, geom, 3)
    assert facets.total_area == pytest.approx(2 * (2 * 1 + 1 * 0.5 + 0.5 * 2), rel=1e-12)
    box = geom_facets(mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="box" size="1 0.5 0.25"/></worldbody></mujoco>'), 0, 3)

    def area_per_direction(f, tol):
        out = []
        for axis in range(3):
            for sign in (1.0, -1.0):
                target = np.zeros(3)
                target[axis] = sign
                out.append(f.area[np.abs(f.normal - target).max(1) < tol].sum())
        return sorted(out)

    np.testing.assert_allclose(area_per_direction(facets, 1e-9), area_per_direction(box, 1e-12),
                               rtol=1e-12)
    assert facets.count == 12 * 9  # 12 triangles, each into 3^2
    volume = (np.einsum("ij,ij->i", facets.centroid, facets.normal) * facets.area).sum() / 3
    assert volume == pytest.approx(1.0, rel=1e-12)  # outward: positive, the box's 2 x 1 x 0.5


def test_open_mesh_is_refused_naming_the_geom(model):
    with pytest.raises(ValueError, match="openmesh.*not watertight"):
        geom_facets(model, gid(model, "openmesh"), 2)


@pytest.mark.parametrize("resolution", [1, 257, 0, -4, 2.5, True, "8", None])
def test_bad_resolution_is_refused(model, resolution):
    with pytest.raises(ValueError, match=r"resolution must be an integer in \[2, 256\]"):
        geom_facets(model, 0, resolution)


def test_bad_geom_is_refused(model):
    for geom_id in (-1, model.ngeom, 1.0, None):
        with pytest.raises(ValueError, match="geom_id must be an integer in"):
            geom_facets(model, geom_id, 4)
    for name, kind in (("plane", "PLANE"), ("hfield", "HFIELD")):
        with pytest.raises(ValueError, match=f"{name}.*mjGEOM_{kind}"):
            geom_facets(model, gid(model, name), 4)


def test_facets_validate_their_arrays():
    with pytest.raises(ValueError, match="area must be > 0"):
        Facets(centroid=np.zeros((1, 3)), normal=[[0, 0, 1.0]], area=[0.0])
    with pytest.raises(ValueError, match="normal must have shape"):
        Facets(centroid=np.zeros((2, 3)), normal=[[0, 0, 1.0]], area=[1.0, 1.0])


# ---- the 2D law -------------------------------------------------------------------------


def test_generic_normalisation_alpha_z_0_pi_over_2_is_one():
    alpha_x, alpha_z = alpha(0.0, PI / 2)
    assert alpha_z == pytest.approx(1.0, abs=1e-15)
    assert alpha_x == pytest.approx(0.0, abs=1e-15)


def test_series_matches_the_written_out_formula_and_its_mirror_symmetry():
    rng = np.random.default_rng(7)
    beta, gamma = rng.uniform(-PI, PI, 200), rng.uniform(-PI, PI, 200)
    alpha_x, alpha_z = alpha(beta, gamma)
    np.testing.assert_allclose(alpha_z, alpha_z_written(beta, gamma), atol=1e-14)
    np.testing.assert_allclose(alpha_x, alpha_x_written(beta, gamma), atol=1e-14)
    # mirror e -> -e: (beta, gamma) -> (-beta, pi - gamma), alpha_x flips; period pi in beta
    mirror_x, mirror_z = alpha(-beta, PI - gamma)
    np.testing.assert_allclose(mirror_z, alpha_z, atol=1e-14)
    np.testing.assert_allclose(mirror_x, -alpha_x, atol=1e-14)
    shifted_x, shifted_z = alpha(beta + PI, gamma)
    np.testing.assert_allclose(shifted_z, alpha_z, atol=1e-14)
    np.testing.assert_allclose(shifted_x, alpha_x, atol=1e-14)


# ---- facet stress -----------------------------------------------------------------------


def test_horizontal_plate_pushed_down_feels_zeta_depth_upward():
    depth = np.array([0.01, 0.03])
    stress = facet_stress([[0, 0, -1.0]] * 2, [0, 0, -0.2], depth, ZETA)
    np.testing.assert_allclose(stress, np.column_stack([0 * depth, 0 * depth, ZETA * depth]),
                               rtol=1e-14, atol=1e-9)


def test_box_pushed_down_feels_zeta_area_depth_from_its_bottom_only():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="box" size="0.05 0.03 0.005"/></worldbody></mujoco>')
    facets = geom_facets(model, 0, 4)
    z_centre, z_surface = -0.04, 0.0
    loads = facet_forces(facets, [0.3, -0.1, z_centre], np.eye(3), [0, 0, -0.1], z_surface, ZETA)
    bottom_depth = z_surface - (z_centre - 0.005)
    bottom_area = 4 * 0.05 * 0.03
    np.testing.assert_allclose(loads.total_force, [0, 0, ZETA * bottom_area * bottom_depth],
                               rtol=1e-12, atol=1e-9)
    # the side facets have n . v = 0 exactly (not leading): no stress; the top trails
    side = np.abs(facets.normal[:, 2]) < 0.5
    assert np.all(loads.stress[side] == 0.0)
    assert np.all(loads.stress[facets.normal[:, 2] > 0.5] == 0.0)
    np.testing.assert_allclose(loads.total_torque([0.3, -0.1, z_centre]), 0.0, atol=1e-9)
    # the same box turned 90 degrees about z: the same bottom, the same force
    turned = facet_forces(facets, [0.3, -0.1, z_centre], [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
                          [0, 0, -0.1], z_surface, ZETA)
    np.testing.assert_allclose(turned.total_force, loads.total_force, rtol=1e-12)


def test_vertical_plate_dragged_along_its_normal():
    depth = np.array([0.02])
    beta, gamma = attack_and_intrusion_angles([[1.0, 0, 0]], [0.2, 0, 0])
    assert beta[0] == pytest.approx(PI / 2) and gamma[0] == pytest.approx(0.0)
    expected_x = alpha_x_written(PI / 2, 0.0)  # C11 cos(pi) + C01 + C-11 cos(-pi) = 0.370
    expected_z = alpha_z_written(PI / 2, 0.0)  # A00 - A10 = 0.037
    assert expected_x == pytest.approx(0.370) and expected_z == pytest.approx(0.037)
    stress = facet_stress([[1.0, 0, 0]], [0.2, 0, 0], depth, ZETA)
    np.testing.assert_allclose(stress[0], ZETA * depth[0] * np.array([-expected_x, 0, expected_z]),
                               rtol=1e-13)


def test_vertical_plate_dragged_obliquely_adds_the_in_plate_sliding_drag():
    # velocity at phi from the normal in the horizontal plane: in-plane part weighted by
    # cos(phi), sliding part -alpha_x(0, 0) sin(phi) along y (alpha_x(0, 0) = C11 + C01 + C-11)
    depth, phi = 0.05, 0.6
    stress = facet_stress([[1.0, 0, 0]], [math.cos(phi), math.sin(phi), 0], [depth], ZETA)[0]
    alpha_y = C11 + C01 + C_11
    expected = ZETA * depth * np.array([-math.cos(phi) * alpha_x_written(PI / 2, 0.0),
                                        -math.sin(phi) * alpha_y,
                                        math.cos(phi) * alpha_z_written(PI / 2, 0.0)])
    np.testing.assert_allclose(stress, expected, rtol=1e-13)


def test_inclined_plate_pushed_down():
    # lower face of a plate at beta = pi/4 rising along +x (normal (sin b, 0, -cos b))
    b, depth = PI / 4, 0.03
    normal = [[math.sin(b), 0, -math.cos(b)]]
    beta, gamma = attack_and_intrusion_angles(normal, [0, 0, -1.0])
    assert beta[0] == pytest.approx(b) and gamma[0] == pytest.approx(PI / 2)
    stress = facet_stress(normal, [0, 0, -1.0], [depth], ZETA)[0]
    expected = ZETA * depth * np.array([-alpha_x_written(b, PI / 2), 0.0,
                                        alpha_z_written(b, PI / 2)])
    np.testing.assert_allclose(stress, expected, rtol=1e-13)
    assert expected[0] < 0 < expected[2]  # pushed back against the face's lean, and lifted


def random_leading_rows(count, seed):
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=(count, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    velocity = rng.normal(size=(count, 3))
    lead = np.einsum("ij,ij->i", normal, velocity) > 0
    return normal[lead], velocity[lead], rng.uniform(0.001, 0.1, lead.sum())


def test_mirror_in_y_gives_the_mirrored_stress():
    normal, velocity, depth = random_leading_rows(400, 3)
    flip = np.array([1.0, -1.0, 1.0])
    stress = facet_stress(normal, velocity, depth, ZETA)
    mirrored = facet_stress(normal * flip, velocity * flip, depth, ZETA)
    np.testing.assert_allclose(mirrored, stress * flip, atol=1e-9 * ZETA)
    assert np.all(np.linalg.norm(stress, axis=1) > 0)


def test_rotation_about_the_vertical_rotates_the_stress():
    normal, velocity, depth = random_leading_rows(400, 4)
    c, s = math.cos(1.1), math.sin(1.1)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    stress = facet_stress(normal, velocity, depth, ZETA)
    turned = facet_stress(normal @ rot.T, velocity @ rot.T, depth, ZETA)
    np.testing.assert_allclose(turned, stress @ rot.T, atol=1e-9 * ZETA)


def test_zero_above_surface_trailing_and_at_rest_and_linear_in_depth():
    normal, velocity, depth = random_leading_rows(100, 5)
    assert np.all(facet_stress(normal, velocity, -depth, ZETA) == 0.0)
    assert np.all(facet_stress(normal, velocity, 0.0 * depth, ZETA) == 0.0)
    assert np.all(facet_stress(normal, -velocity, depth, ZETA) == 0.0)  # trailing
    assert np.all(facet_stress(normal, 0.0 * velocity, depth, ZETA) == 0.0)  # at rest
    once = facet_stress(normal, velocity, depth, ZETA)
    np.testing.assert_allclose(facet_stress(normal, velocity, 2.5 * depth, ZETA), 2.5 * once,
                               rtol=1e-13)
    # rate independent: only the direction of v enters
    np.testing.assert_allclose(facet_stress(normal, 7.0 * velocity, depth, ZETA), once,
                               rtol=1e-12)


def test_box_dragged_sideways_feels_its_front_face():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="box" size="0.02 0.04 0.03"/></worldbody></mujoco>')
    facets = geom_facets(model, 0, 5)
    z_centre = -0.1
    medium = Rft3dMedium(zeta=ZETA)
    points = np.zeros(3) + facets.centroid + [0, 0, z_centre]
    velocity = rigid_point_velocity(points, [0, 0, z_centre], [0.3, 0, 0], [0, 0, 0])
    loads = medium.forces(facets, [0, 0, z_centre], np.eye(3).ravel(), velocity, 0.0)
    front_area = (2 * 0.04) * (2 * 0.03)
    expected = ZETA * front_area * (-z_centre) * np.array(
        [-alpha_x_written(PI / 2, 0), 0.0, alpha_z_written(PI / 2, 0)])
    np.testing.assert_allclose(loads.total_force, expected, rtol=1e-12)


def test_bad_input_names_the_parameter():
    n, v, d = [[0, 0, -1.0]], [0, 0, -1.0], [0.01]
    for zeta in (0.0, -1.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ValueError, match="zeta must be a finite number > 0"):
            facet_stress(n, v, d, zeta)
        with pytest.raises(ValueError, match="zeta must be a finite number > 0"):
            Rft3dMedium(zeta=zeta)
    with pytest.raises(ValueError, match="normal must be unit vectors"):
        facet_stress([[0, 0, -2.0]], v, d, ZETA)
    with pytest.raises(ValueError, match="normal must have shape"):
        facet_stress([0, 0, -1.0], v, d, ZETA)
    with pytest.raises(ValueError, match="velocity must have shape"):
        facet_stress(n, [[0, 0, -1.0]] * 2, d, ZETA)
    with pytest.raises(ValueError, match="depth must have shape"):
        facet_stress(n, v, [0.01, 0.02], ZETA)
    with pytest.raises(ValueError, match="depth must be finite"):
        facet_stress(n, v, [float("nan")], ZETA)
    with pytest.raises(ValueError, match="coefficients must be an RftCoefficients"):
        facet_stress(n, v, d, ZETA, coefficients={"A": 1})
    with pytest.raises(ValueError, match=r"coefficients.A must be a 3 x 2 table"):
        RftCoefficients(A=((1.0,),), B=GENERIC.B, C=GENERIC.C, D=GENERIC.D)
    with pytest.raises(ValueError, match=r"Fourier index \(m, n\)"):
        RftCoefficients.from_terms(A={(2, 0): 1.0})
    facets = Facets(centroid=[[0, 0, -0.01]], normal=n, area=[1e-4])
    with pytest.raises(ValueError, match="geom_mat must be a rotation"):
        facet_forces(facets, [0, 0, 0], 2 * np.eye(3), v, 0.0, ZETA)
    with pytest.raises(ValueError, match="geom_pos must be a finite"):
        facet_forces(facets, [0, 0], np.eye(3), v, 0.0, ZETA)
    with pytest.raises(ValueError, match="z_surface must be a finite height"):
        facet_forces(facets, [0, 0, 0], np.eye(3), v, float("nan"), ZETA)
    with pytest.raises(ValueError, match="facets must be a Facets"):
        facet_forces(None, [0, 0, 0], np.eye(3), v, 0.0, ZETA)


def test_submerged_sphere_pushed_down_converges_to_the_integral():
    # Lower hemisphere leads; a facet at polar angle t from the bottom has beta = t,
    # gamma = pi/2, alpha_z = (A00 + B01) + (A10 + B11 + B-11) cos 2t and depth H + R cos t, so
    # F_z = 2 pi zeta R^2 int_0^1 (H + R c)(c0 - c2 + 2 c2 c^2) dc. Measured quadrature error
    # (lat-long cells, the equator band's n . v > 0 only below it): N=8 +1.15e-2,
    # 16 +2.80e-3, 32 +6.96e-4 (O(N^-2)); the horizontal force cancels to < 1e-16 relative.
    radius, centre_depth = 0.02, 0.05
    model = mujoco.MjModel.from_xml_string(
        f'<mujoco><worldbody><geom type="sphere" size="{radius}"/></worldbody></mujoco>')
    c0, c2 = A00 + B01, A10 + B11 + B_11
    exact = 2 * PI * ZETA * radius**2 * (centre_depth * (c0 - c2 + 2 * c2 / 3)
                                         + radius * ((c0 - c2) / 2 + 2 * c2 / 4))
    errors = {}
    for n in (8, 16, 32):
        loads = facet_forces(geom_facets(model, 0, n), [0.1, 0.2, -centre_depth], np.eye(3),
                             [0, 0, -0.05], 0.0, ZETA)
        assert np.abs(loads.total_force[:2]).max() < 1e-12 * exact
        errors[n] = loads.total_force[2] / exact - 1.0
        assert 0.0 < errors[n] < 1.0 / n**2
    assert 3.5 < errors[16] / errors[32] < 4.5


def test_nearly_horizontal_facet_lift_depends_on_the_tilt_azimuth_as_documented():
    # The documented limit of the Treers decomposition (rft3d module docstring): the lift of a
    # facet tilted by 1e-6 rad, moving 0.5 rad below the horizontal, is (A00 + A10) |v23| +
    # (B11 + B01 + B-11) sin(0.5) with |v23| = 1 (tilt along the motion: 0.675) or sin(0.5)
    # (tilt across it: 0.479); the horizontal stress is -alpha_x(0, 0) cos(0.5) either way.
    down = 0.5
    velocity = [math.cos(down), 0.0, -math.sin(down)]
    lifts, horizontal = [], []
    for azimuth in (0.0, PI / 2):
        normal = np.array([[1e-6 * math.cos(azimuth), 1e-6 * math.sin(azimuth), -1.0]])
        normal /= np.linalg.norm(normal)
        stress = facet_stress(normal, velocity, [1.0], 1.0)[0]
        lifts.append(stress[2])
        horizontal.append(stress[:2])
    b_sum = B11 + B01 + B_11
    assert lifts[0] == pytest.approx(A00 + A10 + b_sum * math.sin(down), rel=1e-5)
    assert lifts[1] == pytest.approx((A00 + A10 + b_sum) * math.sin(down), rel=1e-5)
    assert lifts[0] == pytest.approx(0.675, abs=5e-4) and lifts[1] == pytest.approx(0.479, abs=5e-4)
    for h in horizontal:
        np.testing.assert_allclose(h, [-(C11 + C01 + C_11) * math.cos(down), 0.0], atol=1e-6)
    flat = facet_stress([[0, 0, -1.0]], velocity, [1.0], 1.0)[0]
    assert flat[2] == pytest.approx(lifts[0], rel=1e-5)  # exactly flat: the frame of v
