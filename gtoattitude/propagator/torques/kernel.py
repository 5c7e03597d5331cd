"""Compiled per-pass torque step for ensembles: ``torques.torque_step`` as one loop over the members.

Same arithmetic as the readable numpy reference :func:`gtoattitude.propagator.torques.between_passes.torque_step`
(tests/propagator/test_torques.py compares the two to rounding), fused into one loop over the
members so that the four torques, their per-torque budget and the new axis cost one pass over
memory instead of ~40 array temporaries: the reference takes ~0.2 s per pass for 1e5 members,
which would make the torques cost several times the FMF kick (scripts/bench_propagate.py, D).

The SRP table is interpolated linearly on its uniform theta_s grid (``np.interp``'s result to
rounding).  The loop is a ``gtoattitude._jit.Kernel``: compiled, or its own source run in
CPython with the same numbers bit for bit, as the switch says (``"auto"``: compiled from
THRESHOLD members).
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..._jit import Kernel
from ..._jit import (
    kernel_math as math,  # math with float64 results on the plain path (_jit)
)
from .between_passes import TORQUES, RevolutionIntegrals, TorqueModel

_GG, _SRP, _DIP, _EDDY = (TORQUES.index(n) for n in ("gravity_gradient", "solar_pressure", "residual_dipole",
                                                     "eddy_current"))


def _kernel(z, H, on, gg_k, gg, sun, W, theta_step, tau, dipole, B1, eddy_k, G, scale, z_out, H_out, dz_out, dh_out):
    n_members = z.shape[0]
    n_table = tau.shape[0]
    dh = np.empty((4, 3))
    for i in range(n_members):
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        h = H[i]
        for k in range(4):
            dh[k, 0] = 0.0
            dh[k, 1] = 0.0
            dh[k, 2] = 0.0
        if on[0]:  # gravity gradient: (I_z - I_t) (M z) x z   (GG3)
            g = i if gg.shape[0] > 1 else 0
            mx = gg[g, 0, 0] * zx + gg[g, 0, 1] * zy + gg[g, 0, 2] * zz
            my = gg[g, 1, 0] * zx + gg[g, 1, 1] * zy + gg[g, 1, 2] * zz
            mz = gg[g, 2, 0] * zx + gg[g, 2, 1] * zy + gg[g, 2, 2] * zz
            dh[0, 0] = gg_k * (my * zz - mz * zy)
            dh[0, 1] = gg_k * (mz * zx - mx * zz)
            dh[0, 2] = gg_k * (mx * zy - my * zx)
        if on[1]:  # solar pressure: tau(theta_s) in (x0, y0, z0) times W
            r = i if sun.shape[0] > 1 else 0
            sx, sy, sz = sun[r, 0], sun[r, 1], sun[r, 2]
            cos_t = min(1.0, max(-1.0, zx * sx + zy * sy + zz * sz))
            px, py, pz = sx - cos_t * zx, sy - cos_t * zy, sz - cos_t * zz
            norm = math.sqrt(px * px + py * py + pz * pz)
            if norm > 1e-12:
                x0x, x0y, x0z = px / norm, py / norm, pz / norm
            else:  # any x0 normal to z (solar_pressure.spin_frame's fallback)
                if abs(zx) < 0.9:
                    hx, hy, hz = 1.0, 0.0, 0.0
                else:
                    hx, hy, hz = 0.0, 1.0, 0.0
                fx, fy, fz = zy * hz - zz * hy, zz * hx - zx * hz, zx * hy - zy * hx
                fn = math.sqrt(fx * fx + fy * fy + fz * fz)
                x0x, x0y, x0z = fx / fn, fy / fn, fz / fn
            y0x, y0y, y0z = zy * x0z - zz * x0y, zz * x0x - zx * x0z, zx * x0y - zy * x0x
            u = math.acos(cos_t) / theta_step
            j = min(int(u), n_table - 2)
            f = u - j
            w = W[i if W.shape[0] > 1 else 0]
            t0 = (tau[j, 0] * (1.0 - f) + tau[j + 1, 0] * f) * w
            t1 = (tau[j, 1] * (1.0 - f) + tau[j + 1, 1] * f) * w
            t2 = (tau[j, 2] * (1.0 - f) + tau[j + 1, 2] * f) * w
            dh[1, 0] = t0 * x0x + t1 * y0x + t2 * zx
            dh[1, 1] = t0 * x0y + t1 * y0y + t2 * zy
            dh[1, 2] = t0 * x0z + t1 * y0z + t2 * zz
        if on[2]:  # residual dipole: m z x int B dt
            r = i if B1.shape[0] > 1 else 0
            bx, by, bz = B1[r, 0], B1[r, 1], B1[r, 2]
            dh[2, 0] = dipole * (zy * bz - zz * by)
            dh[2, 1] = dipole * (zz * bx - zx * bz)
            dh[2, 2] = dipole * (zx * by - zy * bx)
        if on[3]:  # eddy currents: k_e omega [G z - tr(G) z], omega = H / I_z
            r = i if G.shape[0] > 1 else 0
            tr = G[r, 0, 0] + G[r, 1, 1] + G[r, 2, 2]
            c = eddy_k * h
            dh[3, 0] = c * (G[r, 0, 0] * zx + G[r, 0, 1] * zy + G[r, 0, 2] * zz - tr * zx)
            dh[3, 1] = c * (G[r, 1, 0] * zx + G[r, 1, 1] * zy + G[r, 1, 2] * zz - tr * zy)
            dh[3, 2] = c * (G[r, 2, 0] * zx + G[r, 2, 1] * zy + G[r, 2, 2] * zz - tr * zz)
        ax, tx, ty, tz = 0.0, 0.0, 0.0, 0.0
        s_row = i if scale.shape[0] > 1 else 0
        for k in range(4):  # each torque's impulse times its factor (TorqueModel.scale)
            dh[k, 0] *= scale[s_row, k]
            dh[k, 1] *= scale[s_row, k]
            dh[k, 2] *= scale[s_row, k]
            a = dh[k, 0] * zx + dh[k, 1] * zy + dh[k, 2] * zz
            qx, qy, qz = (dh[k, 0] - a * zx) / h, (dh[k, 1] - a * zy) / h, (dh[k, 2] - a * zz) / h
            dz_out[i, k, 0], dz_out[i, k, 1], dz_out[i, k, 2] = qx, qy, qz
            dh_out[i, k] = a
            ax += a
            tx += dh[k, 0]
            ty += dh[k, 1]
            tz += dh[k, 2]
        a = tx * zx + ty * zy + tz * zz
        ux, uy, uz = zx + (tx - a * zx) / h, zy + (ty - a * zy) / h, zz + (tz - a * zz) / h
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        z_out[i, 0], z_out[i, 1], z_out[i, 2] = ux / un, uy / un, uz / un
        H_out[i] = h + a


def _array(ndim, dtype=types.float64, readonly=True):
    return types.Array(dtype, ndim, "C", readonly=readonly)


_SIGNATURE = types.void(_array(2), _array(1), _array(1, types.boolean), types.float64, _array(3), _array(2), _array(1),
                        types.float64, _array(2), types.float64, _array(2), types.float64, _array(3), _array(2),
                        _array(2, readonly=False), _array(1, readonly=False), _array(3, readonly=False),
                        _array(2, readonly=False))
THRESHOLD = 5_000  # members (of the call, or of the job: members x passes) from which "auto" compiles `_kernel`:
# ~0.08 ms each as plain Python (~0.4 s) against ~0.5 s of loading from numba's cache, ~2-4 s of compiling
_KERNEL = Kernel(_kernel, threshold=THRESHOLD, signatures={None: _SIGNATURE})


def torque_step_arrays(model: TorqueModel, integrals: RevolutionIntegrals, spin_axis, angular_momentum,
                       rows=slice(None), path=None):
    """(z+, |H|+, Delta z (N, 4, 3), Delta |H| (N, 4)) of ``torques.torque_step``, compiled.

    Each field of ``integrals`` has leading size 1 (shared by the members) or N (one row per
    member); ``rows`` picks the members' rows of ``model.scale``.  Inputs are trusted but for
    the size of those rows (checked: the loop does not check its indices).  ``path``:
    ``"plain"``, ``"compiled"`` or ``"auto"`` (default: the switch of ``gtoattitude._jit``).
    """
    enabled = model.enabled
    on = np.array([name in enabled for name in TORQUES])
    z = np.ascontiguousarray(spin_axis, dtype=float)
    H = np.ascontiguousarray(angular_momentum, dtype=float)
    n = z.shape[0]
    i_t = model.transverse_inertia if model.transverse_inertia is not None else model.axial_inertia
    gg_k = float(model.axial_inertia - i_t)
    table = model.solar_pressure
    tau = np.zeros((2, 3)) if table is None else np.ascontiguousarray(table.tau)
    step = np.pi if table is None else float(table.theta[1] - table.theta[0])
    scale = np.ascontiguousarray(model.scale_rows(rows), dtype=float)
    if scale.shape[0] not in (1, n):
        raise ValueError(f"model.scale must have 1 or {n} rows (one per member), got {scale.shape[0]}")
    outs = np.empty((n, 3)), np.empty(n), np.empty((n, len(TORQUES), 3)), np.empty((n, len(TORQUES)))
    _KERNEL.pick(n, path=path)(
        z, H, on, gg_k, np.ascontiguousarray(integrals.gg_matrix, dtype=float).reshape(-1, 3, 3),
        np.ascontiguousarray(integrals.sun_direction, dtype=float).reshape(-1, 3),
        np.ascontiguousarray(integrals.pressure_impulse, dtype=float).reshape(-1), step, tau,
        float(model.residual_dipole), np.ascontiguousarray(integrals.field_impulse, dtype=float).reshape(-1, 3),
        float(model.eddy_coefficient) / model.axial_inertia,
        np.ascontiguousarray(integrals.field_gram, dtype=float).reshape(-1, 3, 3), scale, *outs)
    return outs
