"""Independent pure-Python model of the built-in ``pair`` gearbox (MODEL.md §2-§6).

One loose wheel W5 driven by the prescribed input through one helical mesh, rigid
shafts, ``far_flank = "nearest"``, the paper's friction sign (always resisting), no
extra drag. Written from MODEL.md alone: it shares no code with ``kernels/`` or
``geometry.py``. Only the primary data (teeth, module, angles, face width, backlash,
addendum, shifts, phase, inertia, journal, viscosity, excitation harmonics) are read
from the resolved case; every derived quantity is recomputed here from §3.

Differences from the kernel, on purpose:

* the contact lines are integrated at every evaluation at the exact mesh phase
  (Gauss-Legendre on each part of each line inside the active zone), not
  interpolated from an 8192-node table;
* every part is split where ``u_s = ω_p ρ_p − ω_w ρ_w`` really changes sign,
  ``ξ* = ω_w g / (ω_p + ω_w)``, not at the fixed pitch point ``ξ_P``;
* the point formulas of §5 (``w``, ``f``) are integrated, not the tabulated
  moments; ``u`` and ``u_s`` are formed per point;
* time integration is SciPy's adaptive LSODA (Radau agrees to 0.2 pm at the same
  tolerances) with a terminal event at every flank switch (``h_drive = h_coast``),
  so the load jump of ``nearest`` is hit exactly instead of being stepped over.

State: ``e = r_bw cos β_b q`` [m] with ``q = φ_w − κ φ_in`` the wheel's deviation from
its kinematic angle (``κ = r_bp / r_bw``), so ``h_drive = C_b/2 + e`` and
``h_coast = C_b/2 − e``; integrated in µm (``y = [e, ė]·1e6``) so that both
components are O(1-10) and the tolerances mean film nanometres.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

GAUSS_POINTS = 10  # per part; the kernel's tables use 8
ROLL = 4.0  # w_roll = η 4 u r_eq / h
SQUEEZE = 3.0 * math.sqrt(2.0) * math.pi  # w_sq = η 3√2π (r_eq/h)^{3/2} max(−ḣ, 0)
UM = 1e6


@dataclass
class PairReference:
    """The pair model's data in SI, derived from a resolved ``pair`` case."""

    # mesh inputs
    z_p: int
    z_w: int
    m_n: float
    alpha_n: float
    beta: float
    b: float
    backlash: float
    h_a: float
    x_p: float
    x_w: float
    phi0: float
    # wheel, journal, lubricant
    inertia: float
    r_s: float
    l_j: float
    clearance: float
    eta: float
    # input: φ̈ = Σ A sin(ω t + θ) about the mean speed Ω
    mean_speed: float
    exc_omega: np.ndarray
    exc_accel: np.ndarray
    exc_phase: np.ndarray
    # scale factors for deliberately broken variants (the test's self-check)
    petrov_scale: float = 1.0
    squeeze_scale: float = 1.0
    friction_scale: float = 1.0

    @classmethod
    def from_case(cls, case, series, **scales):
        """Primary data of ``case`` (built-in ``pair``) and its excitation ``series``."""
        gb = case.gearbox
        assert len(gb.meshes) == 1 and len(gb.wheels) == 1, "the pair gearbox only"
        assert gb.model.far_flank == "nearest" and gb.model.friction == "paper"
        g = gb.meshes[0].geometry
        wheel = gb.wheels[0]
        j = gb.journals[wheel.name]
        assert j.extra_torque == 0.0 and j.extra_viscous == 0.0
        return cls(
            z_p=g.teeth_driver, z_w=g.teeth_driven, m_n=g.normal_module,
            alpha_n=g.normal_pressure_angle, beta=g.helix_angle, b=g.face_width,
            backlash=g.backlash, h_a=g.addendum_coefficient, x_p=g.shift_driver,
            x_w=g.shift_driven, phi0=g.phase, inertia=wheel.inertia, r_s=j.radius,
            l_j=j.length, clearance=j.clearance, eta=case.viscosity_pa_s,
            mean_speed=float(series.mean_speed), exc_omega=np.asarray(series.omega, float),
            exc_accel=np.asarray(series.accel, float),
            exc_phase=np.asarray(series.phase, float), **scales)

    def __post_init__(self):
        # MODEL.md §3, transverse plane.
        self.alpha_t = math.atan(math.tan(self.alpha_n) / math.cos(self.beta))
        self.beta_b = math.asin(math.sin(self.beta) * math.cos(self.alpha_n))
        self.cos_bb = math.cos(self.beta_b)
        self.tan_bb = math.tan(self.beta_b)
        r_p = self.z_p * self.m_n / (2 * math.cos(self.beta))
        r_w = self.z_w * self.m_n / (2 * math.cos(self.beta))
        self.r_bp = r_p * math.cos(self.alpha_t)
        self.r_bw = r_w * math.cos(self.alpha_t)
        r_ap = r_p + (self.h_a + self.x_p) * self.m_n
        r_aw = r_w + (self.h_a + self.x_w) * self.m_n
        self.g = (r_p + r_w) * math.sin(self.alpha_t)
        self.xi_s = self.g - math.sqrt(r_aw**2 - self.r_bw**2)
        self.xi_e = math.sqrt(r_ap**2 - self.r_bp**2)
        self.xi_pitch = self.r_bp * math.tan(self.alpha_t)
        self.p_bt = 2 * math.pi * self.r_bp / self.z_p
        self.kappa = self.r_bp / self.r_bw
        inv_at = math.tan(self.alpha_t) - self.alpha_t
        s_tp = ((math.pi / 2 + 2 * self.x_p * math.tan(self.alpha_n)) * self.m_n
                / math.cos(self.beta)
                - self.backlash / (2 * math.cos(self.alpha_t) * self.cos_bb))
        s_bp = self.r_bp * (s_tp / r_p + 2 * inv_at)
        self.psi_c = s_bp + 2 * self.r_bp * self.alpha_t - 2 * self.xi_s
        self.lead = self.b * self.tan_bb
        # every line index that can meet the active zone, with margin
        n = int(math.ceil((self.xi_e - self.xi_s + self.lead) / self.p_bt)) + 2
        self.j = np.arange(-n, n + 1, dtype=float)
        self.nodes, self.weights = np.polynomial.legendre.leggauss(GAUSS_POINTS)
        self.petrov_coeff = math.pi * self.r_s**3 * self.l_j / self.clearance  # × η ω
        self.scale = self.r_bw * self.cos_bb  # e = scale · q
        self.n_switch = 0

    # ------------------------------------------------------------------ input (§2)
    def input_motion(self, t):
        """``(φ_in, φ̇_in, φ̈_in)`` at scalar ``t``: exact integrals, ``φ_in(0) = 0``."""
        arg = self.exc_omega * t + self.exc_phase
        s, c = np.sin(arg), np.cos(arg)
        a = self.exc_accel
        w = self.exc_omega
        acc = float(a @ s)
        vel = self.mean_speed - float((a / w) @ c)
        ang = (self.mean_speed * t - float((a / w**2) @ s)
               + float((a / w**2) @ np.sin(self.exc_phase)))
        return ang, vel, acc

    # ------------------------------------------------------------ one flank (§3, §5)
    def flank(self, offset, h, hdot, om_p, om_w):
        """Load ``W`` [N] and friction torque on the wheel ``T_f`` [N m] of one flank.

        ``offset`` is the flank's ``mod(·, p_bt)`` term: its lines are
        ``ξ = ξ_s + offset + j p_bt + z tan β_b``, ``z ∈ [0, b]``.
        """
        t = self.tan_bb
        xi0 = self.xi_s + offset + self.j * self.p_bt
        z_lo = np.clip((self.xi_s - xi0) / t, 0.0, self.b)
        z_hi = np.clip((self.xi_e - xi0) / t, 0.0, self.b)
        xi_star = om_w * self.g / (om_p + om_w)  # u_s = 0 here
        z_st = np.clip((xi_star - xi0) / t, z_lo, z_hi)
        za = np.concatenate([z_lo, z_st])
        zb = np.concatenate([z_st, z_hi])
        x0 = np.concatenate([xi0, xi0])
        keep = zb > za
        za, zb, x0 = za[keep], zb[keep], x0[keep]
        half = 0.5 * (zb - za)
        z = 0.5 * (za + zb)[:, None] + half[:, None] * self.nodes
        dl = (half[:, None] * self.weights) / self.cos_bb  # dl = dz / cos β_b
        xi = x0[:, None] + z * t
        rho_p = xi
        rho_w = self.g - xi
        r_eq = rho_p * rho_w / ((rho_p + rho_w) * self.cos_bb)
        u = 0.5 * (om_p * rho_p + om_w * rho_w)
        u_s = om_p * rho_p - om_w * rho_w
        closing = max(-hdot, 0.0)
        w = self.eta * (ROLL * u * r_eq / h
                        + self.squeeze_scale * SQUEEZE * (r_eq / h) ** 1.5 * closing)
        f = math.pi * self.eta * np.abs(u_s) * np.sqrt(r_eq / (2.0 * h))
        load = float(np.sum(w * dl))
        torque = -self.friction_scale * float(np.sum(f * rho_w * dl))
        return load, torque

    # ---------------------------------------------------------- equations (§4, §6)
    def accel(self, t, e, edot, flank):
        """``ë`` [m/s²] with the loaded flank fixed (``"drive"`` or ``"coast"``)."""
        phi, w_in, a_in = self.input_motion(t)
        om_p = w_in
        om_w = self.kappa * w_in + edot / self.scale
        half = 0.5 * self.backlash
        if flank == "drive":
            off = (self.r_bp * phi + self.phi0) % self.p_bt
            load, t_f = self.flank(off, half + e, edot, om_p, om_w)
            mesh = self.r_bw * self.cos_bb * load
        else:
            off = (self.psi_c - self.lead - self.r_bp * phi - self.phi0) % self.p_bt
            load, t_f = self.flank(off, half - e, -edot, om_p, om_w)
            mesh = -self.r_bw * self.cos_bb * load
        t_pet = self.petrov_scale * self.petrov_coeff * self.eta * om_w
        qdd = (mesh + t_f - t_pet) / self.inertia - self.kappa * a_in
        return self.scale * qdd

    def static_e(self):
        """Film offset ``e`` [m] of the torque balance at ``t = 0`` (``ė = 0``, drive flank)."""
        half = 0.5 * self.backlash

        def residual(e):
            return self.accel(0.0, e, 0.0, "drive")

        return brentq(residual, -half * (1 - 1e-9), -1e-3 * half, xtol=1e-18, rtol=1e-14)

    def simulate(self, e0, t_end, rtol=1e-12, atol_um=1e-10, method="LSODA"):
        """Integrate from ``e(0) = e0``, ``ė(0) = 0`` to ``t_end``.

        Returns a list of ``(t0, t1, dense)`` segments; ``dense(t)`` gives
        ``[e, ė]`` in µm, µm/s. Each segment keeps one loaded flank and ends at a
        flank switch (``e = 0``).
        """
        segments = []
        t0, y = 0.0, np.array([e0 * UM, 0.0])
        flank = "drive" if e0 <= 0.0 else "coast"

        def rhs(t, yy, flank):
            return [yy[1], UM * self.accel(t, yy[0] / UM, yy[1] / UM, flank)]

        def switch(t, yy, flank):
            return yy[0]

        switch.terminal = True
        while t0 < t_end:
            switch.direction = 1.0 if flank == "drive" else -1.0
            sol = solve_ivp(rhs, (t0, t_end), y, method=method, rtol=rtol,
                            atol=[atol_um, atol_um * 1e4], dense_output=True,
                            events=switch, args=(flank,), first_step=1e-7)
            if not sol.success:
                raise RuntimeError(sol.message)
            segments.append((t0, sol.t[-1], sol.sol))
            if sol.status == 1:  # flank switch
                t0 = float(sol.t_events[0][0])
                y = sol.y_events[0][0].copy()
                y[0] = 0.0
                flank = "coast" if flank == "drive" else "drive"
                self.n_switch += 1
            else:
                break
        return segments


def sample(segments, times):
    """``e`` [m] of a segmented solution at ``times`` [s]."""
    out = np.empty(times.size)
    done = np.zeros(times.size, bool)
    for t0, t1, dense in segments:
        sel = (~done) & (times >= t0) & (times <= t1)
        out[sel] = dense(times[sel])[0] / UM
        done |= sel
    assert done.all(), "times outside the integrated window"
    return out
