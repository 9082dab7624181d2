"""The symbolic derivation: generated code up to date, and the paper's identities."""

import sympy as sp

from ezr.planning import derivation


def test_generated_code_is_up_to_date():
    committed = derivation.GENERATED_PATH.read_text(encoding="utf-8")
    assert committed == derivation.generate_source(), (
        "src/ezr/_generated.py differs from the derivation: run python -m ezr.planning.derivation"
    )


def test_omega_of_7_is_angular_velocity_of_rotation():
    t = sp.Symbol("t")
    th, ph = sp.Function("theta")(t), sp.Function("phi")(t)
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(-ph), -sp.sin(-ph)], [0, sp.sin(-ph), sp.cos(-ph)]])
    ry = sp.Matrix([[sp.cos(th), 0, sp.sin(th)], [0, 1, 0], [-sp.sin(th), 0, sp.cos(th)]])
    rot = rx * ry
    skew = sp.simplify(rot.diff(t) * rot.T)
    omega = sp.Matrix([skew[2, 1], skew[0, 2], skew[1, 0]])
    expected = sp.Matrix([-ph.diff(t), th.diff(t) * sp.cos(ph), -th.diff(t) * sp.sin(ph)])
    assert sp.simplify(omega - expected) == sp.zeros(3, 1)
    # R·e_z is the direction of the CoM in (3)-(5).
    direction = rot * sp.Matrix([0, 0, 1])
    assert sp.simplify(
        direction - sp.Matrix([sp.sin(th), sp.cos(th) * sp.sin(ph), sp.cos(th) * sp.cos(ph)])
    ) == sp.zeros(3, 1)


def test_tensor_form_equals_printed_euler_equations_with_product_signs_converted():
    wx, wy, wz, dwx, dwy, dwz = sp.symbols("wx wy wz dwx dwy dwz")
    ixx, iyy, izz, pxy, pxz, pyz = sp.symbols("Ixx Iyy Izz Pxy Pxz Pyz")
    # Printed (6), with Ixy, Ixz, Iyz products of inertia (+∫xy dm).
    printed = sp.Matrix(
        [
            ixx * dwx - (iyy - izz) * wy * wz - (wy**2 - wz**2) * pyz
            - (wx * wy + dwz) * pxz + (wx * wz - dwy) * pxy,
            iyy * dwy - (izz - ixx) * wz * wx - (wz**2 - wx**2) * pxz
            - (wy * wz + dwx) * pxy + (wy * wx - dwz) * pyz,
            izz * dwz - (ixx - iyy) * wx * wy - (wx**2 - wy**2) * pxy
            - (wz * wx + dwy) * pyz + (wz * wy - dwx) * pxz,
        ]
    )  # fmt: skip
    # Tensor entries are the negated products of inertia, as in (11)/(12).
    tensor = sp.Matrix([[ixx, -pxy, -pxz], [-pxy, iyy, -pyz], [-pxz, -pyz, izz]])
    w, dw = sp.Matrix([wx, wy, wz]), sp.Matrix([dwx, dwy, dwz])
    assert sp.expand(tensor * dw + w.cross(tensor * w) - printed) == sp.zeros(3, 1)
    # Mixing the printed (6) with the tensor entries of (12) flips every product term.
    wrong = printed.subs({pxy: -pxy, pxz: -pxz, pyz: -pyz}, simultaneous=True)
    assert sp.expand(tensor * dw + w.cross(tensor * w) - wrong) != sp.zeros(3, 1)


def test_component_form_12_agrees_with_tensor_form_11():
    d = derivation.derive()
    th, ph = d.state[:2]
    z, x0, y0, z0, m = d.params[:5]
    jxx, jyy, jzz, jxy, jxz, jyz = d.params[6:12]
    r = z / (sp.cos(th) * sp.cos(ph))
    x, y, zz = r * sp.sin(th), r * sp.cos(th) * sp.sin(ph), r * sp.cos(th) * sp.cos(ph)
    printed_12 = {
        (0, 0): jxx + m * ((y - y0) ** 2 + (zz - z0) ** 2),
        (2, 2): jzz + m * ((x - x0) ** 2 + (y - y0) ** 2),
        (1, 1): jyy + m * ((zz - z0) ** 2 + (x - x0) ** 2),
        (1, 2): jyz - m * (y - y0) * (zz - z0),
        (0, 1): jxy - m * (x - x0) * (y - y0),
        (0, 2): jxz - m * (x - x0) * (zz - z0),
    }
    for (i, j), expr in printed_12.items():
        assert sp.simplify(d.inertia[i, j] - expr) == 0


def test_zmp_equations_are_linear_in_the_angular_accelerations():
    d = derivation.derive()
    for eq in d.residual:
        for acc in d.accel:
            assert sp.diff(eq, acc, 2) == 0
    # IAMR zero: the system is the 3-D LIPM, whose matrix is independent of the inertia.
    names = dict(zip(derivation.PARAMETER_NAMES, d.params, strict=True))
    lipm = d.matrix.subs({names["w_euler"]: 0, names["w_rate"]: 0})
    assert all(sp.diff(lipm, s) == sp.zeros(2, 2) for s in d.params[6:12])
    # The IAMR input enters the right-hand side only, linearly, as in (13): b gains
    # (-L̇y_in, +L̇x_in) and A does not depend on it.
    ldx, ldy = names["ldx_in"], names["ldy_in"]
    assert sp.diff(d.matrix, ldx) == sp.zeros(2, 2) == sp.diff(d.matrix, ldy)
    assert sp.simplify(sp.diff(d.rhs, ldy) - sp.Matrix([1, 0])) == sp.zeros(2, 1)
    assert sp.simplify(sp.diff(d.rhs, ldx) - sp.Matrix([0, -1])) == sp.zeros(2, 1)
