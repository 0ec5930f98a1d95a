"""The Numba functions of :mod:`tiremodels.mor.compiled_step` (imported only with Numba).

Module-level, so that Numba caches them on disk: the compile (about half a minute) happens
once per installation, not once per process.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from tiremodels.mor.compiled_step import _road_height

road_height = njit(cache=True)(_road_height)


@intrinsic
def call_c(typingctx: Any, address: Any, arg: Any, res: Any, iw: Any, w: Any) -> Any:
    """``f(arg, res, iw, w, 0)`` of CasADi's generated C at ``address``."""
    signature = types.int32(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        pointer = ir.IntType(8).as_pointer()
        function_type = ir.FunctionType(ir.IntType(32), [pointer] * 4 + [ir.IntType(32)])
        function = builder.inttoptr(args[0], function_type.as_pointer())
        pointers = [builder.inttoptr(value, pointer) for value in args[1:]]
        return builder.call(function, [*pointers, ir.Constant(ir.IntType(32), 0)])

    return signature, codegen


#: The intrinsic as Numba calls it (without the typing context its definition takes).
_call_c: Any = call_c


@njit(cache=True)
def penalty(depth: float, smoothing: float) -> tuple[float, float]:
    """The penalty law's effective penetration [m] and slope [-] (``RoadContact._penalty``)."""
    if smoothing <= 0.0:
        return max(depth, 0.0), 1.0 if depth > 0.0 else 0.0
    slope = min(max(depth / smoothing, 0.0), 1.0)
    if depth < smoothing:
        return 0.5 * slope * max(depth, 0.0), slope
    return depth - 0.5 * smoothing, slope


@njit(cache=True)
def window_gap(A: Any, S: Any, current: Any, i: int, time: float) -> tuple[float, float, float]:
    """Window node ``i``'s road coordinate [m], road height [m] (NaN off the table) and depth
    below the road [m], with ``current = [V_x; V_z] q`` of the window."""
    n_window = A.window_z.size
    s = A.position[i, 0] + current[i] + S.speed * time + S.start
    height = road_height(S.road_first, S.road_spacing, A.road, s)
    depth = height + S.road_offset - (A.position[i, 1] + current[n_window + i])
    return s, height, depth


@njit(cache=True)
def element_sum(K: Any, address: int, q: Any) -> int:
    """``K.gathered = sum_e w_e r_e(u_ref + V q)`` on the used dofs, by the C kernel; status.

    ``K`` holds a kernel's arrays (``_Arrays`` or ``_Rim``): the basis rows of the used dofs
    that move and their indices, the used dofs' reference, the row map, the weights, the
    kernel's inputs, outputs and work arrays.
    """
    moved = K.basis_used @ q
    u_used = K.reference_used.copy()
    for j in range(K.moving.size):
        u_used[K.moving[j]] += moved[j]
    for row in range(K.unique_of_row.size):
        K.kernel_u[row] = u_used[K.unique_of_row[row]]
    K.arg_pointers[0] = K.kernel_u.ctypes.data
    K.arg_pointers[1] = K.parameters.ctypes.data
    K.res_pointers[0] = K.kernel_r.ctypes.data
    K.res_pointers[1] = K.kernel_checks.ctypes.data
    _call_c(
        address,
        K.arg_pointers.ctypes.data,
        K.res_pointers.ctypes.data,
        K.work_int.ctypes.data,
        K.work_real.ctypes.data,
    )
    for check in K.kernel_checks:
        if check <= 0.0:  # NaN passes, as in the Python kernels
            return 2
    K.gathered[:] = 0.0
    for row in range(K.unique_of_row.size):
        K.gathered[K.unique_of_row[row]] += K.weights[row] * K.kernel_r[row]
    return 0


@njit(cache=True)
def structure(A: Any, address: int, q: Any) -> tuple[Any, int]:
    """``V^T sum_e xi_e r_e(u_ref + V q)`` at the sampled elements; status."""
    status = element_sum(A, address, q)
    if status != 0:
        return np.zeros(q.size), status
    gathered = np.empty(A.moving.size)
    for j in range(A.moving.size):
        gathered[j] = A.gathered[A.moving[j]]
    return A.basis_used.T @ gathered, 0


@njit(cache=True)
def sample(
    A: Any,
    S: Any,
    R: Any,
    address: int,
    q: Any,
    rate: Any,
    acceleration: Any,
    pressure: Any,
    time: float,
) -> tuple[float, float, float, float, int]:
    """``(Fx, Fz, My, normal force)`` of an output sample, as ``ReducedSystem``'s; status.

    The axle reaction from the rim rows summed into the force and moment (``_reaction``: the
    rim elements' internal force by their C kernel, the linear groups' rows, the projected
    mass, damping, ALE and cavity rows; :class:`~tiremodels.mor.compiled_step._Rim`) and the
    sum of the window nodes' normal forces on the road table. ``address = 0`` returns at once
    (:func:`~tiremodels.mor.compiled_step.warm_up`).
    """
    if address == 0:
        return 0.0, 0.0, 0.0, 0.0, 1
    status = element_sum(R, address, q)
    if status != 0:
        return 0.0, 0.0, 0.0, 0.0, status
    resultant = (
        R.linear_constant
        + R.linear_rows @ q
        + R.mass_rows @ acceleration
        + R.damping_rows @ rate
        + S.omega * (R.gyroscopic_rows @ rate)
        - S.omega**2 * (R.softening_rows @ q + R.load)
        - R.coupling_rows @ pressure
    )
    for i in range(R.fixed_used.size):
        if R.fixed_used[i] >= 0:
            internal = R.gathered[R.fixed_used[i]]
            for j in range(3):
                resultant[j] += R.resultant[j, i] * internal
    air = R.air @ pressure
    fx = resultant[0] + air[0]
    fz = resultant[1] + air[1]
    my = resultant[2]
    normal = 0.0
    n_window = A.window_z.size
    current = A.rows_xz @ q
    for i in range(n_window):
        _, height, depth = window_gap(A, S, current, i, time)
        if math.isnan(height):
            return fx, fz, my, normal, 3
        normal += A.stiffness[i] * penalty(depth, S.smoothing)[0]
    return fx, fz, my, normal, 0


@njit(cache=True)
def balance(
    A: Any,
    S: Any,
    a_new: Any,
    matrix: Any,
    offset: Any,
    u_start: Any,
    v_start: Any,
    time: float,
    on: Any,
    x_coefficients: Any,
    z_coefficients: Any,
) -> tuple[Any, int, int]:
    """The step's residual at ``a_new``, the touching nodes and their factor rows.

    The linear part of the balance is ``matrix @ a_new + offset`` (:func:`linear_part`);
    ``u_start + c_u a_new`` and ``v_start + c_v a_new`` are the alpha-weighted displacement
    and velocity. Returns the residual, the number of touching nodes (``on[:count]``, window
    indices) and a status. Row ``j`` of the contact's right factor is
    ``x_coefficients[j] . (V_x, V_z, (D V)_x)_i`` for the node's x row and
    ``z_coefficients[j] . (V_x, V_z)_i`` for its z row, with the step's ``c_u``, ``c_v``.
    """
    k = A.basis_used.shape[1]
    h = S.h
    c_u = (1.0 - S.alpha_f) * S.beta * h * h
    c_v = (1.0 - S.alpha_f) * S.gamma * h
    q = u_start[:k] + c_u * a_new[:k]
    force, status = structure(A, S.address, q)
    if status != 0:
        return force, 0, status
    residual = matrix @ a_new + offset
    residual[:k] += force
    n_window = A.window_z.size
    current = A.rows_xz @ q
    slip = np.zeros(0)
    convected = np.zeros(0)
    if S.friction > 0.0:
        rate = v_start[:k] + c_v * a_new[:k]
        slip = A.rows_xz[:n_window] @ rate
        convected = A.rows_convective @ q
    count = 0
    for i in range(n_window):
        s, height, depth = window_gap(A, S, current, i, time)
        if math.isnan(height):
            return residual, 0, 3
        effective, slope_p = penalty(depth, S.smoothing)
        normal = A.stiffness[i] * effective
        k_on = A.stiffness[i] * slope_p
        if normal == 0.0 and k_on == 0.0:
            continue
        slope = 0.0
        curvature = 0.0
        if depth > 0.0:
            d = S.slope_step
            plus = road_height(S.road_first, S.road_spacing, A.road, s + d)
            minus = road_height(S.road_first, S.road_spacing, A.road, s - d)
            if math.isnan(plus) or math.isnan(minus):
                return residual, 0, 3
            slope = (plus - minus) / (2.0 * d)
            curvature = (plus - 2.0 * height + minus) / (d * d)
        r_x = normal * slope
        r_z = -normal
        k_xx = k_on * slope * slope + normal * curvature
        k_xz = -k_on * slope
        k_zx = k_xz
        k_zz = k_on
        damping = 0.0
        if S.friction > 0.0:
            spin = A.window_z[i] + convected[i] + A.convective_offset[i]
            velocity = slip[i] + S.omega * spin
            shape = math.tanh((velocity + S.speed) / S.slip_regularisation)
            r_x += S.friction * normal * shape
            k_xx += S.friction * shape * k_on * slope
            k_xz -= S.friction * shape * k_on
            damping = S.friction * normal * (1.0 - shape * shape) / S.slip_regularisation
        vx = A.rows_xz[i]
        vz = A.rows_xz[n_window + i]
        for column in range(k):
            residual[column] += r_x * vx[column] + r_z * vz[column]
        on[count] = i
        x_coefficients[count, 0] = c_u * k_xx + c_v * damping
        x_coefficients[count, 1] = c_u * k_xz
        x_coefficients[count, 2] = c_u * S.omega * damping
        z_coefficients[count, 0] = c_u * k_zx
        z_coefficients[count, 1] = c_u * k_zz
        count += 1
    return residual, count, 0


@njit(cache=True)
def solve(
    A: Any, rhs: Any, count: int, on: Any, x_coefficients: Any, z_coefficients: Any
) -> tuple[Any, bool]:
    """``(A_kept + W R)^{-1} rhs`` by the Woodbury identity.

    The step matrix is ``A + W R``: ``A`` the kept part (mass, viscous, kept structural
    tangent) and ``W R`` the contact's, with ``W`` the touching nodes' basis rows
    ``[V_x; V_z]^T`` and ``R``'s rows combinations of the same rows and the convective
    ``(D V)_x`` rows with the nodes' coefficients. With ``P = A^{-1} [V_x; V_z]^T`` over all
    window nodes and ``G = [V_x; V_z; (D V)_x] P``, formed once per kept tangent, the
    capacitance ``I + R A^{-1} W`` is a gather of ``G`` weighted by the coefficients
    (``docs/theory/mem.md`` section 4.1).
    """
    y = A.inverse @ rhs
    if count == 0:
        return y, True
    k = A.basis_used.shape[1]
    n_window = A.window_z.size
    m = 2 * count
    capacitance = np.zeros((m, m))
    projected = np.zeros(m)
    yk = np.ascontiguousarray(y[:k])
    for j in range(count):
        i = on[j]
        ax, az, ac = x_coefficients[j, 0], x_coefficients[j, 1], x_coefficients[j, 2]
        bx, bz = z_coefficients[j, 0], z_coefficients[j, 1]
        gx_row = A.coupled[i]
        gz_row = A.coupled[n_window + i]
        gc_row = A.coupled[2 * n_window + i]
        for col in range(count):
            c = on[col]
            for half in range(2):
                column = c + half * n_window
                gx, gz, gc = gx_row[column], gz_row[column], gc_row[column]
                capacitance[j, col + half * count] = ax * gx + az * gz + ac * gc
                capacitance[count + j, col + half * count] = bx * gx + bz * gz
        capacitance[j, j] += 1.0
        capacitance[count + j, count + j] += 1.0
        wx = A.rows_xz[i] @ yk
        wz = A.rows_xz[n_window + i] @ yk
        projected[j] = ax * wx + az * wz + ac * (A.rows_convective[i] @ yk)
        projected[count + j] = bx * wx + bz * wz
    weights = np.linalg.solve(capacitance, projected)
    if not np.all(np.isfinite(weights)):
        return y, False
    n = y.size
    for col in range(count):
        c = on[col]
        wx, wz = weights[col], weights[count + col]
        px = A.inverse_columns_t[c]
        pz = A.inverse_columns_t[n_window + c]
        for row in range(n):
            y[row] -= wx * px[row] + wz * pz[row]
    return y, True


@njit(cache=True)
def linear_part(
    A: Any, S: Any, u_pred: Any, v_pred: Any, u_old: Any, v_old: Any, a_old: Any
) -> tuple[Any, Any, Any, Any]:
    """The step's linear balance ``M a_m + C v_f + L u_f + c = matrix a_new + offset``.

    With ``u_f = u_start + c_u a_new``, ``v_f = v_start + c_v a_new``,
    ``a_m = (1 - alpha_m) a_new + alpha_m a_old``; returns the matrix, the offset and the two
    starts.
    """
    h = S.h
    c_u = (1.0 - S.alpha_f) * S.beta * h * h
    c_v = (1.0 - S.alpha_f) * S.gamma * h
    u_start = (1.0 - S.alpha_f) * u_pred + S.alpha_f * u_old
    v_start = (1.0 - S.alpha_f) * v_pred + S.alpha_f * v_old
    matrix = (1.0 - S.alpha_m) * A.mass + c_v * A.viscous + c_u * A.linear
    offset = S.alpha_m * (A.mass @ a_old) + A.viscous @ v_start + A.linear @ u_start + A.constant
    return matrix, offset, u_start, v_start


@njit(cache=True)
def merit(
    A: Any,
    S: Any,
    trial: Any,
    matrix: Any,
    offset: Any,
    u_start: Any,
    v_start: Any,
    time: float,
    on: Any,
    x_coefficients: Any,
    z_coefficients: Any,
) -> tuple[Any, int, int, float]:
    """:func:`balance` at a trial point and its merit ``|r|^2 / 2`` (NaN when inadmissible)."""
    residual, count, status = balance(
        A, S, trial, matrix, offset, u_start, v_start, time, on, x_coefficients, z_coefficients
    )
    phi = 0.5 * (residual @ residual) if status == 0 else math.nan
    return residual, count, status, phi


@njit(cache=True)
def converged(norm: float, step: float, u: Any, tolerance: float, scale: float) -> bool:
    return norm <= tolerance * scale or (
        step <= tolerance * max(np.max(np.abs(u)), 1.0) and norm <= math.sqrt(tolerance) * scale
    )


@njit(cache=True)
def newton(
    A: Any,
    S: Any,
    start: Any,
    u_pred: Any,
    v_pred: Any,
    u_old: Any,
    v_old: Any,
    a_old: Any,
    time: float,
    depth: int,
    armijo: float,
    max_backtracks: int,
    max_iterations: int,
) -> tuple[Any, int, int, int]:
    """:func:`~tiremodels.fe.solvers.newton` with Anderson, kept tangent and line search.

    Returns the solution, the iterations, the residual evaluations and a status;
    ``max_iterations = 0`` returns at once (:func:`~tiremodels.mor.compiled_step.warm_up`).
    """
    if max_iterations <= 0:
        return start.copy(), 0, 0, 1
    n = start.size
    n_window = A.window_z.size
    on = np.zeros(n_window, dtype=np.int64)
    x_coefficients = np.zeros((n_window, 3))
    z_coefficients = np.zeros((n_window, 2))
    trial_on = np.zeros(n_window, dtype=np.int64)
    trial_x = np.zeros((n_window, 3))
    trial_z = np.zeros((n_window, 2))
    a = start.copy()
    matrix, offset, u_start, v_start = linear_part(A, S, u_pred, v_pred, u_old, v_old, a_old)
    residual, count, status = balance(
        A, S, a, matrix, offset, u_start, v_start, time, on, x_coefficients, z_coefficients
    )
    evaluations = 1
    if status != 0:
        return a, 0, evaluations, status
    norm = np.max(np.abs(residual))
    if not math.isfinite(norm):
        return a, 0, evaluations, 1
    scale = max(norm, 1.0)
    if norm <= S.tolerance * scale:
        return a, 0, evaluations, 0
    # Anderson's history: the last depth differences of iterates and corrections
    dx = np.zeros((n, depth))
    dd = np.zeros((n, depth))
    stored = 0
    has_last = False
    last_x = np.zeros(n)
    last_d = np.zeros(n)
    rcond = np.finfo(np.float64).eps * max(n, depth)
    for iteration in range(1, max_iterations + 1):
        solution, regular = solve(A, residual, count, on, x_coefficients, z_coefficients)
        if not regular:
            return a, iteration, evaluations, 1
        correction = -solution
        phi = 0.5 * (residual @ residual)
        # the Anderson step (type II), from the history including this correction
        if has_last:
            if stored == depth:
                dx[:, :-1] = dx[:, 1:].copy()
                dd[:, :-1] = dd[:, 1:].copy()
                stored -= 1
            dx[:, stored] = a - last_x
            dd[:, stored] = correction - last_d
            stored += 1
        last_x[:] = a
        last_d[:] = correction
        has_last = True
        accelerated = False
        step_size = 0.0
        trial = a
        trial_residual = residual
        trial_count = count
        if stored > 0:
            differences = np.ascontiguousarray(dd[:, :stored])
            gamma = np.linalg.lstsq(differences, correction, rcond)[0]
            combined = np.ascontiguousarray(dx[:, :stored]) + differences
            step = correction - combined @ gamma
            if np.all(np.isfinite(step)):
                trial = a + step
                trial_residual, trial_count, trial_status, trial_phi = merit(
                    A, S, trial, matrix, offset, u_start, v_start, time, trial_on, trial_x,
                    trial_z,
                )  # fmt: skip
                evaluations += 1
                if trial_status == 3:
                    return a, iteration, evaluations, 3
                if math.isfinite(trial_phi) and trial_phi <= (1.0 - 2.0 * armijo) * phi:
                    accelerated = True
                    step_size = np.max(np.abs(step))
                else:  # the plain step follows, from this iterate: restart the history
                    stored = 0
                    last_x[:] = a
                    last_d[:] = correction
        if not accelerated:
            alpha = 1.0
            for backtrack in range(max_backtracks + 1):
                trial = a + alpha * correction
                trial_residual, trial_count, trial_status, trial_phi = merit(
                    A, S, trial, matrix, offset, u_start, v_start, time, trial_on, trial_x,
                    trial_z,
                )  # fmt: skip
                evaluations += 1
                if trial_status == 3:
                    return a, iteration, evaluations, 3
                finite = math.isfinite(trial_phi)
                if finite and trial_phi <= (1.0 - 2.0 * armijo * alpha) * phi:
                    break
                if backtrack == max_backtracks:
                    return a, iteration, evaluations, 1
                if finite:  # as tiremodels.fe.solvers.newton's line search
                    curvature = trial_phi - phi + 2.0 * phi * alpha
                    candidate = phi * alpha**2 / curvature if curvature > 0 else 0.5 * alpha
                    alpha = min(max(candidate, 0.1 * alpha), 0.5 * alpha)
                else:
                    alpha *= 0.5
            step_size = alpha * np.max(np.abs(correction))
        # the accepted trial, with its contact factors
        a = trial
        residual = trial_residual
        count = trial_count
        on, trial_on = trial_on, on
        x_coefficients, trial_x = trial_x, x_coefficients
        z_coefficients, trial_z = trial_z, z_coefficients
        norm = np.max(np.abs(residual))
        if converged(norm, step_size, a, S.tolerance, scale):
            return a, iteration, evaluations, 0
    return a, max_iterations, evaluations, 1
