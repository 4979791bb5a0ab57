//! The gear-bearing system of docs/model.md §4 in dimensionless form, with its three contact modes.
//!
//! Time τ = ω_n t, lengths over b_c, forces over k̄ b_c. The solver runs in *local* time
//! τ ∈ [0, T], T = 2π/Ω, restarting at 0 each mesh period (the vector field is T-periodic), so
//! that event times keep full precision over 10⁵ periods; absolute time is n·T + τ.
//!
//! Forms (state layouts), all sharing the mesh force of [`GearModel::contact`]:
//! * [`Torsional`] (N = 2): rigid bearings, x only — the single-DOF model of Kahraman & Singh;
//! * [`Bearing3`] (N = 6): y1, y2, x — the paper's "three-DOF" model (rigid rotation removed);
//! * [`Bearing4`] (N = 8): y1, y2, s1 = Rb1θ1, s2 = Rb2θ2 (nominal rotation removed), for
//!   verification: δ(t) must equal the 3-DOF one. It keeps the rigid-body rotation (a common
//!   shift of s1 and s2, neutral): classification and Lyapunov exponents work on its reduced
//!   coordinates ([`Form::reduce`], [`Form::remove_neutral`]), the 3-DOF state.

#![allow(clippy::needless_range_loop)] // fixed-size state arrays indexed in step

mod contact_scan;
pub mod simulate;

use crate::error::{require_finite, require_nonnegative, require_positive, Error, Result};
use crate::mesh::{FrictionArms, Mesh, MeshState};
use crate::ode::OdeSystem;
use std::f64::consts::TAU;
use std::marker::PhantomData;

/// Contact state of the tooth pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Mode {
    /// δ > b: drive-side contact, g = δ − b.
    Drive = 0,
    /// |δ| ≤ b: no contact: no stiffness force, no friction (damping with `MeshDamping::Always`).
    Separated = 1,
    /// δ < −b: back-side contact, g = δ + b.
    Back = 2,
}

impl Mode {
    pub fn from_delta(delta: f64, b: f64) -> Mode {
        if delta > b {
            Mode::Drive
        } else if delta < -b {
            Mode::Back
        } else {
            Mode::Separated
        }
    }
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Where the viscous mesh force 2ζ_m δ' acts (docs/model.md §4.2): only in contact, or in every
/// mode, separated too (Kahraman & Singh 1990, 1991). The stiffness force κ g acts only in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MeshDamping {
    /// 2ζ_m δ' in contact only (a Kelvin–Voigt contact).
    #[default]
    Contact,
    /// 2ζ_m δ' in every mode, separated too.
    Always,
}

impl MeshDamping {
    pub const ALL: [MeshDamping; 2] = [MeshDamping::Contact, MeshDamping::Always];

    pub fn name(self) -> &'static str {
        match self {
            MeshDamping::Contact => "contact",
            MeshDamping::Always => "always",
        }
    }

    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name).ok_or_else(|| {
            let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
            Error::invalid("mesh_damping_mode", format!("must be one of {names:?}, got {name:?}"))
        })
    }

    /// The damping coefficient in `mode`, for the coefficient 2ζ_m.
    #[inline]
    pub fn coefficient(self, mode: Mode, two_zeta: f64) -> f64 {
        match (self, mode) {
            (MeshDamping::Contact, Mode::Separated) => 0.0,
            _ => two_zeta,
        }
    }
}

/// One harmonic of the static transmission error e(τ) = Σ A cos(r Ω τ + ψ) (over b_c).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    pub order: f64,
    pub amplitude: f64,
    pub phase: f64,
}

/// Dimensionless parameters (built and documented in geardyn.system on the Python side).
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// m_e / m_i: how the mesh force accelerates each gear centre.
    pub mass_ratio: [f64; 2],
    /// k_i / (m_i ω_n²).
    pub bearing_stiffness: [f64; 2],
    /// c_i / (m_i ω_n).
    pub bearing_damping: [f64; 2],
    /// F_b,i / (m_i ω_n² b_c): bearing preload accelerations (+ on gear 1, − on gear 2).
    pub preload: [f64; 2],
    /// 2 ζ_m: the mesh damping force is 2ζ_m δ' (in the modes `mesh_damping_mode` says).
    pub mesh_damping: f64,
    /// Whether the mesh damping acts in contact only or in every mode.
    pub mesh_damping_mode: MeshDamping,
    /// W / (k̄ b_c): static normal load, W = T1 / Rb1.
    pub load: f64,
    /// b / b_c.
    pub half_backlash: f64,
    /// Coefficient of friction.
    pub mu: f64,
    /// m_e Rb_i / I_i [1/m]: friction torque → acceleration of the relative coordinate.
    pub arm_coef: [f64; 2],
    /// m_e Rb_i² / I_i (sums to 1): load and mesh force → acceleration of s_i (4-DOF form).
    pub rot_coef: [f64; 2],
    /// Static transmission error harmonics (orders of the mesh frequency).
    pub te: Vec<Harmonic>,
}

impl Params {
    pub fn validate(&self) -> Result<()> {
        for i in 0..2 {
            require_positive(&format!("mass_ratio[{i}]"), self.mass_ratio[i])?;
            require_nonnegative(&format!("bearing_stiffness[{i}]"), self.bearing_stiffness[i])?;
            require_nonnegative(&format!("bearing_damping[{i}]"), self.bearing_damping[i])?;
            require_finite(&format!("preload[{i}]"), self.preload[i])?;
            require_nonnegative(&format!("arm_coef[{i}]"), self.arm_coef[i])?;
            require_positive(&format!("rot_coef[{i}]"), self.rot_coef[i])?;
        }
        if ((self.rot_coef[0] + self.rot_coef[1]) - 1.0).abs() > 1e-9 {
            return Err(Error::invalid(
                "rot_coef",
                format!("must sum to 1 (m_e = 1/Σ Rb²/I), got {:?}", self.rot_coef),
            ));
        }
        require_nonnegative("mesh_damping", self.mesh_damping)?;
        require_finite("load", self.load)?;
        require_positive("half_backlash", self.half_backlash)?;
        require_nonnegative("mu", self.mu)?;
        if self.mu > 0.5 {
            return Err(Error::invalid("mu", format!("must be in [0, 0.5], got {}", self.mu)));
        }
        for (i, h) in self.te.iter().enumerate() {
            require_positive(&format!("te[{i}].order"), h.order)?;
            require_finite(&format!("te[{i}].amplitude"), h.amplitude)?;
            require_finite(&format!("te[{i}].phase"), h.phase)?;
        }
        Ok(())
    }
}

/// The mesh force and what depends on it, at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Contact {
    pub delta: f64,
    pub ddelta: f64,
    /// Mesh force f = κ g + c δ' (c: `damping`); κ g only in contact.
    pub force: f64,
    /// κ in contact, 0 separated.
    pub kappa: f64,
    /// g = δ ∓ b in contact, 0 separated.
    pub gap: f64,
    /// The damping coefficient acting in this mode: 2ζ_m in contact; separated, 2ζ_m with
    /// `MeshDamping::Always`, else 0.
    pub damping: f64,
    /// σ = +1 drive side, −1 back side, 0 separated: friction has magnitude μ|F| and the
    /// direction λ of the drive-side sliding (docs/model.md §4.3; docs/dynamics.md).
    pub sigma: f64,
    pub arms: FrictionArms,
    pub te_rate: f64,
}

/// A state layout of the model: which components make δ, and the accelerations.
pub trait Form<const N: usize>: Copy + Default + Send + Sync {
    /// δ + e = Σ DELTA_i y_i and δ' + e' = Σ DDELTA_i y_i.
    const DELTA: [f64; N];
    const DDELTA: [f64; N];
    const NAME: &'static str;
    fn accelerations(p: &Params, y: &[f64; N], c: &Contact, dy: &mut [f64; N]);
    /// Kinetic + bearing potential energy (mass-weighted by 1/m_e), for the work balance.
    fn energy(p: &Params, y: &[f64; N]) -> f64;
    /// Power of the load and preloads, and of friction on the relative motion (see Power).
    fn external_powers(p: &Params, y: &[f64; N], c: &Contact) -> (f64, f64, f64);
    /// Jump of the carried tangent vectors at a contact event (saltation); forms without
    /// tangent vectors do nothing. `f_minus`/`f_plus`: the RHS just before/after the switch,
    /// `ddelta`: dδ/dτ there (the event function's rate along the old flow).
    #[inline]
    fn apply_saltation(_y: &mut [f64; N], _f_minus: &[f64; N], _f_plus: &[f64; N], _ddelta: f64) {}
    /// How many coordinates [`Form::reduce`] gives.
    const REDUCED: usize = N;
    /// The coordinates the motion's period shows in, appended to `out`: the state, less the
    /// neutral rigid-body rotation a form may keep (it drifts while δ(t) repeats, and does not
    /// act back on the dynamics). Section points are classified on these.
    fn reduce(y: &[f64; N], out: &mut Vec<f64>) {
        out.extend_from_slice(y);
    }
    /// Projects a tangent vector (or the separation of two trajectories) along the neutral
    /// rigid-body directions onto the others, so that a Lyapunov exponent measures only the
    /// coordinates of [`Form::reduce`] (the neutral ones have exponent 0 whatever the motion).
    #[inline]
    fn remove_neutral(_v: &mut [f64; N]) {}
    /// The sizes the relative tolerance of each component is taken of ([`OdeSystem::magnitudes`]):
    /// |yᵢ|, except where a form keeps a neutral rigid-body rotation that drifts.
    #[inline(always)]
    fn magnitudes(y: &[f64; N]) -> [f64; N] {
        y.map(f64::abs)
    }
}

/// Powers at one instant (dimensionless, per m_e): d(energy)/dτ = load + te + parametric −
/// bearing − mesh − friction, exactly, in every mode (docs/dynamics.md, "work balance").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Power {
    pub load: f64,
    pub te: f64,
    pub parametric: f64,
    pub bearing: f64,
    pub mesh: f64,
    pub friction: f64,
}

impl Power {
    pub fn of<const N: usize, F: Form<N>>(p: &Params, y: &[f64; N], c: &Contact) -> Power {
        let (load, bearing, friction) = F::external_powers(p, y, c);
        Power {
            load,
            te: -c.force * c.te_rate,
            parametric: -c.kappa * c.gap * c.ddelta,
            bearing,
            mesh: c.damping * c.ddelta * c.ddelta,
            friction,
        }
    }
    pub fn as_array(&self) -> [f64; 6] {
        [self.load, self.te, self.parametric, self.bearing, self.mesh, self.friction]
    }
}

/// Bearing dissipation Σ (m_i/m_e) c_i/(m_i ω_n) y_i'² and preload power, for y_i' = v.
#[inline]
fn bearing_terms(p: &Params, v: [f64; 2]) -> (f64, f64) {
    let m = [1.0 / p.mass_ratio[0], 1.0 / p.mass_ratio[1]];
    let diss = m[0] * p.bearing_damping[0] * v[0] * v[0] + m[1] * p.bearing_damping[1] * v[1] * v[1];
    let pre = m[0] * p.preload[0] * v[0] - m[1] * p.preload[1] * v[1];
    (diss, pre)
}

#[inline]
fn bearing_energy(p: &Params, x: [f64; 2], v: [f64; 2]) -> f64 {
    let m = [1.0 / p.mass_ratio[0], 1.0 / p.mass_ratio[1]];
    0.5 * (m[0] * (v[0] * v[0] + p.bearing_stiffness[0] * x[0] * x[0])
        + m[1] * (v[1] * v[1] + p.bearing_stiffness[1] * x[1] * x[1]))
}

/// Rigid bearings: y = [x, x'] (Kahraman & Singh's torsional model, with friction if μ > 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct Torsional;

/// y = [y1, y2, x, y1', y2', x'] (docs/model.md §4.4, the solved 3-DOF system).
#[derive(Debug, Clone, Copy, Default)]
pub struct Bearing3;

/// y = [y1, y2, s1, s2, y1', y2', s1', s2'] with s_i = Rb_i θ_i − nominal, over b_c.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bearing4;

/// Friction acceleration of the relative coordinate per unit μ σ f:
/// Σ_j w_j λ_j (m_e Rb1 ρ1,j / I1 + m_e Rb2 ρ2,j / I2).
#[inline]
fn friction_lever(p: &Params, c: &Contact) -> f64 {
    p.arm_coef[0] * c.arms.pinion + p.arm_coef[1] * c.arms.gear
}

impl Form<2> for Torsional {
    const DELTA: [f64; 2] = [1.0, 0.0];
    const DDELTA: [f64; 2] = [0.0, 1.0];
    const NAME: &'static str = "torsional";
    #[inline]
    fn accelerations(p: &Params, y: &[f64; 2], c: &Contact, dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = p.load - c.force - p.mu * c.sigma * c.force * friction_lever(p, c);
    }
    fn energy(_p: &Params, y: &[f64; 2]) -> f64 {
        0.5 * y[1] * y[1]
    }
    fn external_powers(p: &Params, y: &[f64; 2], c: &Contact) -> (f64, f64, f64) {
        (p.load * y[1], 0.0, p.mu * c.sigma * c.force * friction_lever(p, c) * y[1])
    }
}

impl Form<6> for Bearing3 {
    const DELTA: [f64; 6] = [1.0, -1.0, 1.0, 0.0, 0.0, 0.0];
    const DDELTA: [f64; 6] = [0.0, 0.0, 0.0, 1.0, -1.0, 1.0];
    const NAME: &'static str = "bearing3";
    #[inline]
    fn accelerations(p: &Params, y: &[f64; 6], c: &Contact, dy: &mut [f64; 6]) {
        let f = c.force;
        dy[0] = y[3];
        dy[1] = y[4];
        dy[2] = y[5];
        dy[3] =
            -p.bearing_damping[0] * y[3] - p.bearing_stiffness[0] * y[0] - p.mass_ratio[0] * f + p.preload[0];
        dy[4] =
            -p.bearing_damping[1] * y[4] - p.bearing_stiffness[1] * y[1] + p.mass_ratio[1] * f - p.preload[1];
        dy[5] = p.load - f - p.mu * c.sigma * f * friction_lever(p, c);
    }
    fn energy(p: &Params, y: &[f64; 6]) -> f64 {
        bearing_energy(p, [y[0], y[1]], [y[3], y[4]]) + 0.5 * y[5] * y[5]
    }
    fn external_powers(p: &Params, y: &[f64; 6], c: &Contact) -> (f64, f64, f64) {
        let (diss, pre) = bearing_terms(p, [y[3], y[4]]);
        (p.load * y[5] + pre, diss, p.mu * c.sigma * c.force * friction_lever(p, c) * y[5])
    }
}

impl Form<8> for Bearing4 {
    const DELTA: [f64; 8] = [1.0, -1.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0];
    const DDELTA: [f64; 8] = [0.0, 0.0, 0.0, 0.0, 1.0, -1.0, 1.0, -1.0];
    const NAME: &'static str = "bearing4";
    #[inline]
    fn accelerations(p: &Params, y: &[f64; 8], c: &Contact, dy: &mut [f64; 8]) {
        let f = c.force;
        let fr = p.mu * c.sigma * f;
        dy[..4].copy_from_slice(&[y[4], y[5], y[6], y[7]]);
        dy[4] =
            -p.bearing_damping[0] * y[4] - p.bearing_stiffness[0] * y[0] - p.mass_ratio[0] * f + p.preload[0];
        dy[5] =
            -p.bearing_damping[1] * y[5] - p.bearing_stiffness[1] * y[1] + p.mass_ratio[1] * f - p.preload[1];
        // I1 θ1'' = T1 − Rb1 F + T_f1, T_f1 = −μσ Σ λ_j F_j ρ1,j; I2 θ2'' = −T2 + Rb2 F + T_f2.
        dy[6] = p.rot_coef[0] * (p.load - f) - fr * p.arm_coef[0] * c.arms.pinion;
        dy[7] = p.rot_coef[1] * (f - p.load) + fr * p.arm_coef[1] * c.arms.gear;
    }
    fn energy(p: &Params, y: &[f64; 8]) -> f64 {
        bearing_energy(p, [y[0], y[1]], [y[4], y[5]])
            + 0.5 * (y[6] * y[6] / p.rot_coef[0] + y[7] * y[7] / p.rot_coef[1])
    }
    fn external_powers(p: &Params, y: &[f64; 8], c: &Contact) -> (f64, f64, f64) {
        let (diss, pre) = bearing_terms(p, [y[4], y[5]]);
        let fr = p.mu * c.sigma * c.force;
        // friction torques on the rotation fluctuations: (m_e Rb_i / I_i) / (m_e Rb_i² / I_i) = 1/Rb_i
        let friction = fr
            * (p.arm_coef[0] / p.rot_coef[0] * c.arms.pinion * y[6]
                - p.arm_coef[1] / p.rot_coef[1] * c.arms.gear * y[7]);
        (p.load * (y[6] - y[7]) + pre, diss, friction)
    }
    // δ and the accelerations depend on s1 − s2 only: a common shift of s1, s2 (or of their
    // rates) is the rigid-body rotation, neutral. The reduced state is the 3-DOF one.
    const REDUCED: usize = 6;
    fn reduce(y: &[f64; 8], out: &mut Vec<f64>) {
        out.extend_from_slice(&[y[0], y[1], y[2] - y[3], y[4], y[5], y[6] - y[7]]);
    }
    #[inline]
    fn remove_neutral(v: &mut [f64; 8]) {
        for (s1, s2) in [(2, 3), (6, 7)] {
            v[s1] -= v[s2];
            v[s2] = 0.0;
        }
    }
    // s1, s2 and their rates carry the rigid-body rotation, which grows without bound (its rate
    // too, with friction) and does not act: relative to |s1|, |s2| the error allowed on
    // s1 − s2, hence on δ, would grow with it. Their tolerance is taken of |s1 − s2| (|s1' − s2'|),
    // the relative rotation δ contains: δ is held as in the 3-DOF form, however far s1, s2 drift
    // (docs/model.md §5.4).
    #[inline(always)]
    fn magnitudes(y: &[f64; 8]) -> [f64; 8] {
        let (rot, rate) = ((y[2] - y[3]).abs(), (y[6] - y[7]).abs());
        [y[0].abs(), y[1].abs(), rot, rot, y[4].abs(), y[5].abs(), rate, rate]
    }
}

/// Everything about the system that does not depend on Ω: parameters and mesh (with its
/// per-interval tables, built once).
#[derive(Debug, Clone)]
pub struct System {
    pub params: Params,
    pub mesh: Mesh,
}

impl System {
    /// Validates the parameters and tabulates the transmission error with the mesh.
    pub fn new(params: Params, mut mesh: Mesh) -> Result<Self> {
        params.validate()?;
        if !params.te.is_empty() {
            let scale: f64 = params.te.iter().map(|h| h.amplitude.abs() * h.order.max(1.0) * TAU).sum();
            mesh.tabulate_excitation(&|u| te_exact(&params.te, u), scale.max(1e-300))?;
        }
        Ok(Self { params, mesh })
    }
}

/// e(u) and de/du of the transmission-error harmonics (the reference the tables are fitted to).
pub fn te_exact(te: &[Harmonic], u: f64) -> [f64; 2] {
    let (mut e, mut de) = (0.0, 0.0);
    for h in te {
        let (s, c) = (TAU * h.order * u + h.phase).sin_cos();
        e += h.amplitude * c;
        de -= h.amplitude * h.order * TAU * s;
    }
    [e, de]
}

/// The model as an ODE system in one mode, on one smooth interval of one mesh period.
///
/// The driver ([`simulate`]) owns it and updates `mode`, the period ([`GearModel::enter_period`])
/// and `interval` at events; `blind` makes the RHS pick mode and interval from the state itself
/// (the paper's way, for the fixed-step RK4 reference that steps over events without locating
/// them).
#[derive(Debug, Clone)]
pub struct GearModel<'a, F> {
    pub params: &'a Params,
    pub mesh: &'a Mesh,
    omega: f64,
    period: f64,
    /// du/dτ = 1/T = Ω/2π: phases and rates by multiplication on the hot path.
    phase_rate: f64,
    pub mode: Mode,
    pub period_index: u64,
    /// period_index mod R: which mesh period of the mesh's revolution this is.
    pub residue: usize,
    /// The mesh's smooth interval the stepper is in (selects the stiffness branch).
    pub interval: usize,
    pub blind: bool,
    form: PhantomData<F>,
}

/// The dimensionless mesh frequencies Ω = ω_h/ω_n the model accepts. Below 1e-3 a mesh period
/// spans more than a thousand natural periods: the response is quasi-static, and one period
/// costs ~10⁴–10⁵ steps (the per-period step budget, `simulate::MAX_STEPS_PER_PERIOD`, allows
/// 10⁷). Above 1e3 a mesh period is a thousandth of the natural period: the mesh is felt only
/// through its mean.
pub const OMEGA_RANGE: (f64, f64) = (1e-3, 1e3);

impl<'a, F> GearModel<'a, F> {
    pub fn new(system: &'a System, omega: f64) -> Result<Self> {
        let (lo, hi) = OMEGA_RANGE;
        if !(omega.is_finite() && (lo..=hi).contains(&omega)) {
            return Err(Error::invalid("omega", format!("must be in [{lo}, {hi}], got {omega}")));
        }
        Ok(Self {
            params: &system.params,
            mesh: &system.mesh,
            omega,
            period: TAU / omega,
            phase_rate: omega / TAU,
            mode: Mode::Drive,
            period_index: 0,
            residue: 0,
            interval: 0,
            blind: false,
            form: PhantomData,
        })
    }

    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Mesh period T = 2π/Ω in τ.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Start mesh period n (absolute index): the tooth pairs in contact follow from it.
    #[inline]
    pub fn enter_period(&mut self, n: u64) {
        self.period_index = n;
        self.residue = self.mesh.residue(n);
    }

    /// du/dτ = 1/T.
    #[inline]
    pub fn phase_rate(&self) -> f64 {
        self.phase_rate
    }

    /// Mesh phase u = τ/T of local time τ.
    #[inline]
    pub fn phase(&self, tau: f64) -> f64 {
        tau * self.phase_rate
    }

    /// e and de/dτ at phase u, on smooth interval `interval` (tabulated with the mesh).
    #[inline]
    pub fn transmission_error(&self, interval: usize, u: f64) -> (f64, f64) {
        let [e, de_du] = self.mesh.eval_on(interval, self.period_index, u).te;
        (e, de_du * self.phase_rate)
    }

    /// δ, δ', the mesh force and the friction quantities at local time τ.
    #[inline(always)]
    pub fn contact<const N: usize>(&self, tau: f64, y: &[f64; N]) -> Contact
    where
        F: Form<N>,
    {
        let u = self.phase(tau);
        let interval = if self.blind { self.mesh.interval_of(self.residue, u) } else { self.interval };
        let ms = self.mesh.eval_on(interval, self.period_index, u);
        let (e, de) = (ms.te[0], ms.te[1] * self.phase_rate);
        let mut delta = -e;
        let mut ddelta = -de;
        // the zero weights drop out at compile time (fewer additions on the stages' chain)
        for i in 0..N {
            if F::DELTA[i] != 0.0 {
                delta += F::DELTA[i] * y[i];
            }
            if F::DDELTA[i] != 0.0 {
                ddelta += F::DDELTA[i] * y[i];
            }
        }
        let p = self.params;
        let b = p.half_backlash;
        let mode = if self.blind { Mode::from_delta(delta, b) } else { self.mode };
        let damping = p.mesh_damping_mode.coefficient(mode, p.mesh_damping);
        let (gap, sigma) = match mode {
            Mode::Drive => (delta - b, 1.0),
            Mode::Back => (delta + b, -1.0),
            // no stiffness force and no friction (σ = 0); the damping force if it acts here
            Mode::Separated => {
                let force = if damping == 0.0 { 0.0 } else { damping * ddelta };
                return Contact { delta, ddelta, force, damping, te_rate: de, ..Contact::default() };
            }
        };
        let MeshState { kappa, arms, .. } = ms;
        let force = kappa * gap + damping * ddelta;
        Contact { delta, ddelta, force, kappa, gap, damping, sigma, arms, te_rate: de }
    }
}

impl<const N: usize, F: Form<N>> OdeSystem<N> for GearModel<'_, F> {
    #[inline(always)]
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        let c = self.contact(t, y);
        F::accelerations(self.params, y, &c, dy);
    }

    #[inline(always)]
    fn magnitudes(&self, y: &[f64; N]) -> [f64; N] {
        F::magnitudes(y)
    }
}

pub mod tangent;

#[cfg(test)]
mod event_tests;
#[cfg(test)]
mod revolution_tests;
#[cfg(test)]
mod tests;
