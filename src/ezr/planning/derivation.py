"""Symbolic derivation of the single-support dynamics, and generation of ``_generated.py``.

The derivation follows the paper's equations, read as the notes in
``shared/papers/ezr-notes.md`` advise:

* (3)-(5): the CoM in spherical coordinates about the support foot's sole center,
  ``x = r sinθ``, ``y = r cosθ sinφ``, ``z = r cosθ cosφ`` with ``r = z secθ secφ`` so that
  the CoM height ``z`` is constant and ``z̈ = 0`` exactly; or, with ``variable_height``, a
  given ``z(t)`` whose rates ``ż``, ``z̈`` enter as symbols (the ``_vh`` functions).
* (7), (8): the angular velocity ``ω = (−φ̇, θ̇ cosφ, −θ̇ sinφ)`` of ``R = Rx(−φ)·Ry(θ)``.
* (11): the inertia about the CoM updated along the CoM path,
  ``J = J_init + m[(R·R)E₃ − R⊗R]`` with ``R`` the CoM displacement from ``(x0, y0, z0)``.
* Euler's equations in tensor form, ``L̇ = J ω̇ + ω × (J ω)`` (the printed (6) and (12)
  disagree on the sign of the products of inertia), and, for footnote 1's reading of the
  IAMR as ``d/dt{J ω}``, the extra term ``J̇ ω``.
* (13): ``m X g = m x g − m z ẍ − L̇y`` and ``m Y g = m y g − m z ÿ + L̇x`` with ``z̈ = 0``
  (with a variable height, ``g + z̈`` in place of ``g``).

Both ZMP equations are linear in ``θ̈`` and ``φ̈``, so each evaluation solves a 2×2 system
``A [θ̈, φ̈]ᵀ = b``. The IAMR is ``w_euler (J ω̇ + ω × (J ω)) + w_rate J̇ ω + (L̇x_in, L̇y_in,
0)``: the weights ``w_euler`` (Euler's equations) and ``w_rate`` (``J̇ ω``) select the
one-body modes at run time, and the input ``(ldx_in, ldy_in)`` carries an IAMR given from
outside, the whole robot's centroidal angular momentum rate in the ``multibody`` mode.

:func:`derive_cartesian` writes the same IAMR in the CoM's Cartesian coordinates (the
paper's sagittal-lateral interference, :mod:`ezr.planning.coupling`), generated into
``_generated_cartesian.py`` with numpy (it takes arrays).

Run ``python -m ezr.planning.derivation`` to rewrite both files; a test fails if a file in
the repository differs from what this module generates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = [
    "CARTESIAN_ARGS",
    "HEIGHT_NAMES",
    "PARAMETER_NAMES",
    "Derivation",
    "derive",
    "derive_cartesian",
    "generate_cartesian_source",
    "generate_source",
    "write_generated",
]

GENERATED_PATH = Path(__file__).with_name("_generated.py")

# Argument order of every generated function, after the state (and accelerations).
PARAMETER_NAMES = (
    "z",
    "x0",
    "y0",
    "z0",
    "m",
    "g",
    "jxx",
    "jyy",
    "jzz",
    "jxy",
    "jxz",
    "jyz",
    "zmp_x",
    "zmp_y",
    "w_euler",
    "w_rate",
    "ldx_in",
    "ldy_in",
)
#: The height's rates, after the parameters, in the variable-height functions.
HEIGHT_NAMES = ("dz", "ddz")


@dataclass(frozen=True)
class Derivation:
    """The symbolic results of the derivation.

    Attributes:
        state: symbols (θ, φ, θ̇, φ̇).
        accel: symbols (θ̈, φ̈).
        params: symbols in :data:`PARAMETER_NAMES` order.
        position: (x, y, z) of the CoM in the support-foot frame.
        velocity: its first time derivative.
        acceleration: its second time derivative.
        omega: ω of (7).
        inertia: J of (11), a 3×3 matrix.
        iamr_euler: ``J ω̇ + ω × (J ω)``.
        iamr_rate: ``J̇ ω``.
        residual: the two ZMP equations (13) written as ``F = 0``.
        matrix: A with ``A [θ̈, φ̈]ᵀ = b``.
        rhs: b.
        height_rates: the symbols (ż, z̈) of a variable height; empty at a constant one.
    """

    state: tuple[sp.Symbol, ...]
    accel: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    position: sp.Matrix
    velocity: sp.Matrix
    acceleration: sp.Matrix
    omega: sp.Matrix
    inertia: sp.Matrix
    iamr_euler: sp.Matrix
    iamr_rate: sp.Matrix
    residual: sp.Matrix
    matrix: sp.Matrix
    rhs: sp.Matrix
    height_rates: tuple[sp.Symbol, ...] = ()


def derive(variable_height: bool = False) -> Derivation:
    """Derive the single-support ZMP equations from the paper's (3)-(8), (11), (13).

    With ``variable_height`` the CoM height is a given function of time ``z(t)``, its rates
    the symbols ``dz``, ``ddz`` (:data:`HEIGHT_NAMES`, after the parameters), and (13) carries
    ``z̈``: ``m (g + z̈) X = m (g + z̈) x − m z ẍ − L̇y`` and likewise for ``Y``.
    """
    t = sp.Symbol("t")
    th_f, ph_f = sp.Function("theta")(t), sp.Function("phi")(t)
    th, ph, dth, dph, ddth, ddph = sp.symbols("theta phi dtheta dphi ddtheta ddphi")
    params = sp.symbols(" ".join(PARAMETER_NAMES))
    (z, x0, y0, z0, m, g, jxx, jyy, jzz, jxy, jxz, jyz, zmp_x, zmp_y, w_euler, w_rate,
     ldx_in, ldy_in) = params  # fmt: skip
    dz, ddz = sp.symbols(" ".join(HEIGHT_NAMES))

    # The time functions and their symbols (value, rate, acceleration); a constant height
    # has none.
    height: sp.Expr = sp.Function("zc")(t) if variable_height else z
    functions = [(th_f, th, dth, ddth), (ph_f, ph, dph, ddph), (height, z, dz, ddz)]
    to_symbols: dict[sp.Expr, sp.Symbol] = {}
    for f, value, rate, acceleration in functions:
        if f.has(t):
            to_symbols |= {f.diff(t, 2): acceleration, f.diff(t): rate, f: value}

    def sym(expr: sp.Expr) -> sp.Expr:
        return expr.subs(to_symbols)

    # (3)-(5) with r = z secθ secφ: the CoM height z, a constant or z(t).
    r = height / (sp.cos(th_f) * sp.cos(ph_f))
    p = sp.Matrix(
        [r * sp.sin(th_f), r * sp.cos(th_f) * sp.sin(ph_f), r * sp.cos(th_f) * sp.cos(ph_f)]
    )
    dp = p.diff(t)
    ddp = dp.diff(t)

    # (7): ω of R = Rx(−φ)·Ry(θ); ω̇ by differentiation, which gives (8).
    omega = sp.Matrix([-ph_f.diff(t), th_f.diff(t) * sp.cos(ph_f), -th_f.diff(t) * sp.sin(ph_f)])
    domega = omega.diff(t)

    # (11): J = J_init + m[(R·R)E₃ − R⊗R], R the displacement from (x0, y0, z0).
    j_init = sp.Matrix([[jxx, jxy, jxz], [jxy, jyy, jyz], [jxz, jyz, jzz]])
    disp = p - sp.Matrix([x0, y0, z0])
    inertia = j_init + m * ((disp.dot(disp)) * sp.eye(3) - disp * disp.T)
    inertia_rate = inertia.diff(t)

    iamr_euler = inertia * domega + omega.cross(inertia * omega)
    iamr_rate = inertia_rate * omega
    iamr_input = sp.Matrix([ldx_in, ldy_in, 0])
    iamr = w_euler * iamr_euler + w_rate * iamr_rate + iamr_input

    # (13), written as F = 0; z̈ = 0 at a constant height.
    x, y = p[0], p[1]
    load = g + ddp[2] if variable_height else g
    residual = sp.Matrix(
        [
            m * x * load - m * height * ddp[0] - iamr[1] - m * load * zmp_x,
            m * y * load - m * height * ddp[1] + iamr[0] - m * load * zmp_y,
        ]
    )
    residual = residual.applyfunc(sym)
    matrix = residual.jacobian([ddth, ddph])
    rhs = -residual.subs({ddth: 0, ddph: 0})

    return Derivation(
        state=(th, ph, dth, dph),
        accel=(ddth, ddph),
        params=tuple(params),
        position=p.applyfunc(sym),
        velocity=dp.applyfunc(sym),
        acceleration=ddp.applyfunc(sym),
        omega=omega.applyfunc(sym),
        inertia=inertia.applyfunc(sym),
        iamr_euler=iamr_euler.applyfunc(sym),
        iamr_rate=iamr_rate.applyfunc(sym),
        residual=residual,
        matrix=matrix,
        rhs=rhs,
        height_rates=(dz, ddz) if variable_height else (),
    )


def _function_source(
    name: str, args: list[sp.Symbol], outputs: list[sp.Expr], doc: str, returns: list[str]
) -> str:
    replacements, reduced = sp.cse(outputs, symbols=sp.numbered_symbols("c"), optimizations=None)
    printer = PythonCodePrinter({"standard": "python3", "fully_qualified_modules": True})
    lines = [f"def {name}({', '.join(str(a) for a in args)}):"]
    lines.append(f'    """{doc}"""')
    for symbol, expr in replacements:
        lines.append(f"    {symbol} = {printer.doprint(expr)}")
    for out_name, expr in zip(returns, reduced, strict=True):
        lines.append(f"    {out_name} = {printer.doprint(expr)}")
    lines.append(f"    return ({', '.join(returns)})")
    return "\n".join(lines) + "\n"


def _module_functions(d: Derivation, suffix: str) -> list[str]:
    """The system, IAMR and kinematics functions of one derivation, named with ``suffix``."""
    params = list(d.params) + list(d.height_rates)
    state = list(d.state)
    accel = list(d.accel)
    w_euler, w_rate, ldx_in, ldy_in = d.params[-4:]
    iamr = [w_euler * d.iamr_euler[i] + w_rate * d.iamr_rate[i] for i in range(3)]
    iamr = [iamr[0] + ldx_in, iamr[1] + ldy_in, iamr[2]]
    height = "" if not d.height_rates else " The CoM height z(t) with rates dz, ddz."
    system = _function_source(
        f"ss_system{suffix}",
        state + params,
        [d.matrix[0, 0], d.matrix[0, 1], d.matrix[1, 0], d.matrix[1, 1], d.rhs[0], d.rhs[1]],
        f"Coefficients of A [ddtheta, ddphi] = b: returns (a11, a12, a21, a22, b1, b2).{height}",
        ["a11", "a12", "a21", "a22", "b1", "b2"],
    )
    iamr_fn = _function_source(
        f"ss_iamr{suffix}",
        state + accel + params,
        iamr,
        "IAMR about the CoM, w_euler (J dω + ω × Jω) + w_rate (dJ ω) + (ldx_in, ldy_in, 0): "
        f"(ldx, ldy, ldz) [N m].{height}",
        ["ldx", "ldy", "ldz"],
    )
    kinematics = _function_source(
        f"ss_kinematics{suffix}",
        state + accel + [d.params[0], *d.height_rates],
        [*d.position[:2], *d.velocity[:2], *d.acceleration[:2]],
        f"CoM (x, y, dx, dy, ddx, ddy) in the support-foot frame [m, m/s, m/s^2].{height}",
        ["x", "y", "dx", "dy", "ddx", "ddy"],
    )
    return [system, iamr_fn, kinematics]


def generate_source() -> str:
    """Return the text of ``_generated.py``.

    The constant-height functions and, suffixed ``_vh``, the variable-height ones
    (:func:`derive` with ``variable_height``).
    """
    header = (
        '"""Single-support dynamics generated by ``python -m ezr.planning.derivation``.\n\n'
        f"Do not edit. Generated with sympy {sp.__version__} from ``ezr/planning/derivation.py``.\n"
        '"""\n\n'
        "# ruff: noqa\n"
        "# mypy: ignore-errors\n"
        "import math\n\n\n"
    )
    functions = _module_functions(derive(), "") + _module_functions(derive(True), "_vh")
    return header + "\n\n".join(functions)


def write_generated(path: Path = GENERATED_PATH) -> Path:
    """Write the generated module to ``path`` and return it."""
    path.write_text(generate_source(), encoding="utf-8")
    return path


GENERATED_CARTESIAN_PATH = Path(__file__).with_name("_generated_cartesian.py")

#: The CoM state, then the parameters (:data:`~ezr.planning.derivation.PARAMETER_NAMES`
#: without the height, the ZMP reference and the IAMR input, which the IAMR does not use).
CARTESIAN_ARGS = (
    *("x", "y", "z", "dx", "dy", "dz", "ddx", "ddy", "ddz"),
    *(n for n in PARAMETER_NAMES if n not in ("z", "zmp_x", "zmp_y", "ldx_in", "ldy_in")),
)


def derive_cartesian() -> tuple[list[sp.Symbol], list[sp.Expr]]:
    """The arguments (:data:`CARTESIAN_ARGS`) and ``[L̇x, L̇y]`` in Cartesian form.

    The paper leaves its second merit to future work: written in the CoM's Cartesian
    coordinates, the IAMR couples the sagittal and lateral motions ("this task needs
    systematic arrangement of these equations in Cartesian frame"). This is that form,
    from :func:`derive`'s variable-height IAMR (a constant height is ż = z̈ = 0) with the
    inverse of (3)-(5), ``θ = atan2(x, √(y² + z²))``, ``φ = atan2(y, z)``, and their time
    derivatives substituted; ``(x, y, z)`` is the CoM in the support-foot frame. It is
    linear in the accelerations and quadratic in the rates, ``L̇ = A(p) p̈ + ṗᵀ B(p) ṗ``,
    which :mod:`ezr.planning.coupling` splits by plane.
    """
    d = derive(variable_height=True)
    th, ph, dth, dph = d.state
    ddth, ddph = d.accel
    dz, ddz = d.height_rates
    by_name = {str(s): s for s in (*d.params, dz, ddz)}
    x, y, dx, dy, ddx, ddy = sp.symbols("x y dx dy ddx ddy")
    t = sp.Symbol("t")
    xf, yf, zf = (sp.Function(name)(t) for name in ("xc", "yc", "zc"))
    to_symbols: dict[sp.Expr, sp.Expr] = {}
    for f, value, rate, acceleration in ((xf, x, dx, ddx), (yf, y, dy, ddy),
                                         (zf, by_name["z"], dz, ddz)):  # fmt: skip
        to_symbols |= {f.diff(t, 2): acceleration, f.diff(t): rate, f: value}
    theta = sp.atan2(xf, sp.sqrt(yf**2 + zf**2))
    phi = sp.atan2(yf, zf)
    spherical = {th: theta, ph: phi, dth: theta.diff(t), dph: phi.diff(t),
                 ddth: theta.diff(t, 2), ddph: phi.diff(t, 2)}  # fmt: skip
    spherical = {k: v.subs(to_symbols) for k, v in spherical.items()}
    w_euler, w_rate = by_name["w_euler"], by_name["w_rate"]
    iamr = [w_euler * d.iamr_euler[i] + w_rate * d.iamr_rate[i] for i in range(2)]
    local = {"x": x, "y": y, "dx": dx, "dy": dy, "ddx": ddx, "ddy": ddy}
    args = [local[name] if name in local else by_name[name] for name in CARTESIAN_ARGS]
    return args, [e.xreplace(spherical) for e in iamr]


def generate_cartesian_source() -> str:
    """The text of ``_generated_cartesian.py``: ``cartesian_iamr(*CARTESIAN_ARGS)``."""
    args, outputs = derive_cartesian()
    replacements, reduced = sp.cse(outputs, symbols=sp.numbered_symbols("c"), optimizations=None)
    printer = NumPyPrinter({"fully_qualified_modules": True})
    lines = [
        '"""The IAMR in Cartesian form, generated by ``python -m ezr.planning.derivation``.',
        "",
        f"Do not edit. Generated with sympy {sp.__version__} from ``ezr/planning/derivation.py``.",
        '"""',
        "",
        "# ruff: noqa",
        "# mypy: ignore-errors",
        "import numpy",
        "",
        "",
        f"def cartesian_iamr({', '.join(str(a) for a in args)}):",
        '    """(L̇x, L̇y) [N m] of the CoM state in the support-foot frame (arrays broadcast)."""',
    ]
    lines += [f"    {symbol} = {printer.doprint(expr)}" for symbol, expr in replacements]
    lines += [
        f"    ldx = {printer.doprint(reduced[0])}",
        f"    ldy = {printer.doprint(reduced[1])}",
    ]
    lines.append("    return (ldx, ldy)")
    return "\n".join(lines) + "\n"


def write_cartesian(path: Path = GENERATED_CARTESIAN_PATH) -> Path:
    """Write the Cartesian form (:func:`generate_cartesian_source`) to ``path``; return it."""
    path.write_text(generate_cartesian_source(), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(f"wrote {write_generated()}")
    print(f"wrote {write_cartesian()}")
