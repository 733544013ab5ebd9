"""Fossen's 6-DoF marine craft model, compiled with numba.

Everything in this module uses Fossen's conventions (Fossen 2021, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed.): the world frame is NED (x north, y east, z down), the body
frame is FRD (x forward, y starboard, z down), ``eta = [x, y, z, phi, theta, psi]`` and
``nu = [u, v, w, p, q, r]``. The rest of the package works in the tank's z-up world frame and the FLU
body frame; :mod:`dogwalk_env.physics.frames` converts both poses and velocities (a rotation by pi
about x).

Equations (Fossen 2021, eqs. 2.40 and 6.52 with the current entering through nu_r, eq. 10.6)::

    eta_dot = J(eta) nu
    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau,    M = M_RB + M_A

Function names follow PythonVehicleSimulator's ``gnc.py`` (``Smtrx``, ``Rzyx``, ``Tzyx``, ``m2c``,
``gvect``) so each line can be checked against the textbook symbols.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

#: Standard gravity (m/s^2).
GRAVITY: Final[float] = 9.81


@nb.njit(cache=True)
def smtrx(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen 2021, eq. 2.10)."""
    s = np.zeros((3, 3))
    s[0, 1] = -a[2]
    s[0, 2] = a[1]
    s[1, 0] = a[2]
    s[1, 2] = -a[0]
    s[2, 0] = -a[1]
    s[2, 1] = a[0]
    return s


@nb.njit(cache=True)
def rzyx_into(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """Write the rotation matrix R_b^n of the zyx convention (Fossen 2021, eq. 2.18) into ``out``."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    out[0, 0] = cpsi * cth
    out[0, 1] = -spsi * cphi + cpsi * sth * sphi
    out[0, 2] = spsi * sphi + cpsi * cphi * sth
    out[1, 0] = spsi * cth
    out[1, 1] = cpsi * cphi + sphi * sth * spsi
    out[1, 2] = -cpsi * sphi + sth * spsi * cphi
    out[2, 0] = -sth
    out[2, 1] = cth * sphi
    out[2, 2] = cth * cphi


@nb.njit(cache=True)
def rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix R_b^n of the zyx convention (Fossen 2021, eq. 2.18)."""
    r = np.empty((3, 3))
    rzyx_into(phi, theta, psi, r)
    return r


@nb.njit(cache=True)
def tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-angle rate transform T(Theta) (Fossen 2021, eq. 2.28). Singular at theta = +-90 deg."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    t = np.empty((3, 3))
    t[0, 0] = 1.0
    t[0, 1] = sphi * sth / cth
    t[0, 2] = cphi * sth / cth
    t[1, 0] = 0.0
    t[1, 1] = cphi
    t[1, 2] = -sphi
    t[2, 0] = 0.0
    t[2, 1] = sphi / cth
    t[2, 2] = cphi / cth
    return t


@nb.njit(cache=True)
def m2c(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix C(nu) from a 6x6 mass matrix (Fossen 2021, eq. 3.46).

    Valid for both M_RB and M_A; C is skew-symmetric for any symmetric M, so nu^T C nu = 0.
    """
    ms = 0.5 * (m + m.T)
    a = np.ascontiguousarray(ms[0:3, :]) @ np.ascontiguousarray(nu)  # M11 nu1 + M12 nu2
    b = np.ascontiguousarray(ms[3:6, :]) @ np.ascontiguousarray(nu)  # M21 nu1 + M22 nu2
    sa = smtrx(a)
    sb = smtrx(b)
    c = np.zeros((6, 6))
    c[0:3, 3:6] = -sa
    c[3:6, 0:3] = -sa
    c[3:6, 3:6] = -sb
    return c


@nb.njit(cache=True)
def gvect_into(
    weight: float, buoyancy: float, theta: float, phi: float, r_g: np.ndarray, r_b: np.ndarray, out: np.ndarray
) -> None:
    """Write the restoring forces g(eta) (Fossen 2021, eq. 4.6; W, B in N, r_g, r_b in m) into ``out``."""
    gvect_cs_into(weight, buoyancy, np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi), r_g, r_b, out)


@nb.njit(cache=True)
def gvect_cs_into(
    weight: float, buoyancy: float, sth: float, cth: float, sphi: float, cphi: float, r_g: np.ndarray,
    r_b: np.ndarray, out: np.ndarray,
) -> None:
    """:func:`gvect_into` from precomputed sin/cos of theta and phi (the integrator shares them)."""
    out[0], out[1], out[2], out[3], out[4], out[5] = gvect_cs(
        weight, buoyancy, sth, cth, sphi, cphi, r_g[0], r_g[1], r_g[2], r_b[0], r_b[1], r_b[2])


@nb.njit(cache=True)
def gvect_cs(
    w: float, b: float, sth: float, cth: float, sphi: float, cphi: float, xg: float, yg: float, zg: float,
    xb: float, yb: float, zb: float,
) -> tuple[float, float, float, float, float, float]:
    """g(eta) (Fossen 2021, eq. 4.6) from scalars: W, B, sin/cos of theta and phi, r_g and r_b."""
    return (
        (w - b) * sth,
        -(w - b) * cth * sphi,
        -(w - b) * cth * cphi,
        -(yg * w - yb * b) * cth * cphi + (zg * w - zb * b) * cth * sphi,
        (zg * w - zb * b) * sth + (xg * w - xb * b) * cth * cphi,
        -(xg * w - xb * b) * cth * sphi - (yg * w - yb * b) * sth,
    )


@nb.njit(cache=True)
def gvect(weight: float, buoyancy: float, theta: float, phi: float, r_g: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Restoring forces g(eta) of a submerged body (Fossen 2021, eq. 4.6)."""
    g = np.empty(6)
    gvect_into(weight, buoyancy, theta, phi, r_g, r_b, g)
    return g


@nb.njit(cache=True)
def damping(d_lin: np.ndarray, d_quad: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """Damping force D(nu_r) nu_r with D = D_lin + diag(D_quad |nu_r|) (positive magnitudes)."""
    return (d_lin + d_quad * np.abs(nu_r)) * nu_r


@nb.njit(cache=True)
def coriolis_into(m: np.ndarray, nu: np.ndarray, out: np.ndarray) -> None:
    """Write C(nu) nu into ``out`` without forming C. With a = M11 nu1 + M12 nu2 and
    b = M21 nu1 + M22 nu2 (eq. 3.46), C(nu) nu = [nu2 x a, nu1 x a + nu2 x b] (= ``m2c(m, nu) @ nu``)."""
    coriolis_sym_into(symmetric_part(m), nu, out)


@nb.njit(cache=True)
def symmetric_part(m: np.ndarray) -> np.ndarray:
    """0.5 (M + M^T), the part of M that C(nu) depends on (eq. 3.46)."""
    ms = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            ms[i, j] = 0.5 * (m[i, j] + m[j, i])
    return ms


@nb.njit(cache=True)
def coriolis_sym_into(ms: np.ndarray, nu: np.ndarray, out: np.ndarray) -> None:
    """:func:`coriolis_into` from the precomputed symmetric part ``ms`` of M (see :func:`symmetric_part`)."""
    a0 = a1 = a2 = b0 = b1 = b2 = 0.0
    for j in range(6):
        a0 += ms[0, j] * nu[j]
        a1 += ms[1, j] * nu[j]
        a2 += ms[2, j] * nu[j]
        b0 += ms[3, j] * nu[j]
        b1 += ms[4, j] * nu[j]
        b2 += ms[5, j] * nu[j]
    out[0], out[1], out[2], out[3], out[4], out[5] = coriolis_terms(
        a0, a1, a2, b0, b1, b2, nu[0], nu[1], nu[2], nu[3], nu[4], nu[5])


@nb.njit(cache=True)
def coriolis_terms(
    a0: float, a1: float, a2: float, b0: float, b1: float, b2: float, n0: float, n1: float, n2: float,
    n3: float, n4: float, n5: float,
) -> tuple[float, float, float, float, float, float]:
    """C(nu) nu = [nu2 x a, nu1 x a + nu2 x b] from a = M11 nu1 + M12 nu2, b = M21 nu1 + M22 nu2 (eq. 3.46)."""
    return (
        n4 * a2 - n5 * a1,
        n5 * a0 - n3 * a2,
        n3 * a1 - n4 * a0,
        n1 * a2 - n2 * a1 + n4 * b2 - n5 * b1,
        n2 * a0 - n0 * a2 + n5 * b0 - n3 * b2,
        n0 * a1 - n1 * a0 + n3 * b1 - n4 * b0,
    )


@nb.njit(cache=True)
def coriolis(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) nu (see :func:`coriolis_into`)."""
    out = np.empty(6)
    coriolis_into(m, nu, out)
    return out


@nb.njit(cache=True)
def kinematics_into(eta: np.ndarray, nu: np.ndarray, out: np.ndarray) -> None:
    """Write eta_dot = J(eta) nu, J = diag(R_zyx, T_zyx) (Fossen 2021, eq. 2.40), into ``out``."""
    kinematics_cs_into(np.cos(eta[3]), np.sin(eta[3]), np.cos(eta[4]), np.sin(eta[4]), np.cos(eta[5]),
                       np.sin(eta[5]), nu, out)


@nb.njit(cache=True)
def kinematics_cs_into(
    cphi: float, sphi: float, cth: float, sth: float, cpsi: float, spsi: float, nu: np.ndarray, out: np.ndarray
) -> None:
    """:func:`kinematics_into` from precomputed cos/sin of the Euler angles."""
    out[0], out[1], out[2], out[3], out[4], out[5] = kinematics_cs(
        cphi, sphi, cth, sth, cpsi, spsi, nu[0], nu[1], nu[2], nu[3], nu[4], nu[5])


@nb.njit(cache=True)
def kinematics_cs(
    cphi: float, sphi: float, cth: float, sth: float, cpsi: float, spsi: float, u: float, v: float, w: float,
    p: float, q: float, r: float,
) -> tuple[float, float, float, float, float, float]:
    """eta_dot = J(eta) nu (eq. 2.40) from cos/sin of the Euler angles and the scalars of nu."""
    return (
        cpsi * cth * u + (-spsi * cphi + cpsi * sth * sphi) * v + (spsi * sphi + cpsi * cphi * sth) * w,
        spsi * cth * u + (cpsi * cphi + sphi * sth * spsi) * v + (-cpsi * sphi + sth * spsi * cphi) * w,
        -sth * u + cth * sphi * v + cth * cphi * w,
        p + (sphi * q + cphi * r) * sth / cth,
        cphi * q - sphi * r,
        (sphi * q + cphi * r) / cth,
    )


@nb.njit(cache=True)
def kinematics(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """eta_dot = J(eta) nu (Fossen 2021, eq. 2.40)."""
    out = np.empty(6)
    kinematics_into(eta, nu, out)
    return out


@nb.njit(cache=True)
def relative_velocity_into(eta: np.ndarray, nu: np.ndarray, current_ned: np.ndarray, out: np.ndarray) -> None:
    """Write nu_r = nu - [R^T v_c, 0] for an irrotational current v_c in NED (eq. 10.3) into ``out``."""
    relative_velocity_cs_into(np.cos(eta[3]), np.sin(eta[3]), np.cos(eta[4]), np.sin(eta[4]), np.cos(eta[5]),
                              np.sin(eta[5]), nu, current_ned, out)


@nb.njit(cache=True)
def relative_velocity_cs_into(
    cphi: float, sphi: float, cth: float, sth: float, cpsi: float, spsi: float, nu: np.ndarray,
    current_ned: np.ndarray, out: np.ndarray,
) -> None:
    """:func:`relative_velocity_into` from precomputed cos/sin of the Euler angles (nu itself in still water)."""
    for i in range(6):
        out[i] = nu[i]
    if current_ned[0] == 0.0 and current_ned[1] == 0.0 and current_ned[2] == 0.0:
        return
    cu, cv, cw = current_in_body(cphi, sphi, cth, sth, cpsi, spsi, current_ned[0], current_ned[1], current_ned[2])
    out[0] -= cu
    out[1] -= cv
    out[2] -= cw


@nb.njit(cache=True)
def current_in_body(
    cphi: float, sphi: float, cth: float, sth: float, cpsi: float, spsi: float, cx: float, cy: float, cz: float
) -> tuple[float, float, float]:
    """R^T v_c, the current in the body frame (eq. 10.3); rows of R^T are the columns of R (eq. 2.18)."""
    return (
        cpsi * cth * cx + spsi * cth * cy - sth * cz,
        (-spsi * cphi + cpsi * sth * sphi) * cx + (cpsi * cphi + sphi * sth * spsi) * cy + cth * sphi * cz,
        (spsi * sphi + cpsi * cphi * sth) * cx + (-cpsi * sphi + sth * spsi * cphi) * cy + cth * cphi * cz,
    )


@nb.njit(cache=True)
def relative_velocity(eta: np.ndarray, nu: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """nu_r = nu - nu_c (Fossen 2021, eq. 10.3)."""
    out = np.empty(6)
    relative_velocity_into(eta, nu, current_ned, out)
    return out


@nb.njit(cache=True)
def acceleration_into(
    m: np.ndarray,
    m_inv: np.ndarray,
    d_lin: np.ndarray,
    d_quad: np.ndarray,
    weight: float,
    buoyancy: float,
    r_g: np.ndarray,
    r_b: np.ndarray,
    eta: np.ndarray,
    nu_r: np.ndarray,
    tau: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write nu_dot = M^-1 (tau - C(nu_r) nu_r - D(nu_r) nu_r - g(eta)) (Fossen 2021, eq. 10.6) into
    ``out``; ``work`` is a (2, 6) scratch buffer. nu_c_dot = 0 for a constant current (as PythonVehicleSimulator).
    """
    acceleration_cs_into(symmetric_part(m), m_inv, d_lin, d_quad, weight, buoyancy, r_g, r_b, np.sin(eta[4]),
                         np.cos(eta[4]), np.sin(eta[3]), np.cos(eta[3]), nu_r, tau, work, out)


@nb.njit(cache=True)
def acceleration_cs_into(
    ms: np.ndarray,
    m_inv: np.ndarray,
    d_lin: np.ndarray,
    d_quad: np.ndarray,
    weight: float,
    buoyancy: float,
    r_g: np.ndarray,
    r_b: np.ndarray,
    sth: float,
    cth: float,
    sphi: float,
    cphi: float,
    nu_r: np.ndarray,
    tau: np.ndarray,
    work: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`acceleration_into` from the symmetric part of M and precomputed sin/cos of theta, phi."""
    c = work[0]
    g = work[1]
    coriolis_sym_into(ms, nu_r, c)
    gvect_cs_into(weight, buoyancy, sth, cth, sphi, cphi, r_g, r_b, g)
    for j in range(6):
        g[j] = tau[j] - c[j] - (d_lin[j] + d_quad[j] * abs(nu_r[j])) * nu_r[j] - g[j]
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += m_inv[i, j] * g[j]
        out[i] = acc


@nb.njit(cache=True)
def acceleration(
    m: np.ndarray,
    m_inv: np.ndarray,
    d_lin: np.ndarray,
    d_quad: np.ndarray,
    weight: float,
    buoyancy: float,
    r_g: np.ndarray,
    r_b: np.ndarray,
    eta: np.ndarray,
    nu_r: np.ndarray,
    tau: np.ndarray,
) -> np.ndarray:
    """nu_dot of Fossen's model (see :func:`acceleration_into`)."""
    out = np.empty(6)
    acceleration_into(m, m_inv, d_lin, d_quad, weight, buoyancy, r_g, r_b, eta, nu_r, tau, np.empty((2, 6)), out)
    return out


def mass_matrix_rigid_body(mass: float, inertia: np.ndarray, r_g: np.ndarray) -> np.ndarray:
    """M_RB at the CO: H^T(r_g) diag(m I3, I_g) H(r_g) (Fossen 2021, eq. 3.44)."""
    s = np.array([[0.0, -r_g[2], r_g[1]], [r_g[2], 0.0, -r_g[0]], [-r_g[1], r_g[0], 0.0]])
    h = np.eye(6)
    h[0:3, 3:6] = s.T
    m_cg = np.zeros((6, 6))
    m_cg[0:3, 0:3] = mass * np.eye(3)
    m_cg[3:6, 3:6] = np.diag(inertia)
    return h.T @ m_cg @ h
