//! Dormand–Prince 8(5,3) (Hairer's DOP853) with its 7th-order dense output.
//!
//! Coefficients: P. J. Prince & J. R. Dormand, "High order embedded Runge–Kutta formulae",
//! J. Comput. Appl. Math. 7 (1981); error estimator, dense output and controller: E. Hairer,
//! S. P. Nørsett, G. Wanner, "Solving Ordinary Differential Equations I", 2nd ed., §II.5 and
//! §II.10 (code DOP853). Stages are numbered k₀ … k₁₅ from 0: k₀ = f(t, y), k₁ … k₁₁ the
//! stages of a step, k₁₂ = f(t + h, y_new) (the next step's k₀), k₁₃ … k₁₅ the extra stages of
//! the dense output.
//!
//! At tight tolerances an 8th-order method takes far longer steps than DOPRI5: on the gear
//! models at rtol 1e-8 it needs about half the right-hand-side evaluations per mesh period. A
//! step costs 12 evaluations (11 when rejected: f at the new point is evaluated only once the
//! step is accepted). Its dense output needs 3 more, so they are evaluated only when the
//! caller looks inside the step ([`Stepper::densify`](super::Stepper::densify)): most steps of
//! an event-driven run end where no event, sample or statistic needs their interior.

#![allow(clippy::needless_range_loop)] // fixed-size arrays, several operands per index

use super::{
    adaptive::{Controller, EmbeddedRk, Outcome, RkScheme, Spec, Trial},
    pairwise_sum, DenseSegment, OdeSystem, Stats,
};
use crate::error::{Error, Result};

/// Nodes c_s of the stages k_0 … k_15 (k_12 is f at the new point, node 1).
const C: [f64; 16] = [
    0.0,
    0.05260015195876773,
    0.0789002279381516,
    0.1183503419072274,
    0.2816496580927726,
    0.3333333333333333,
    0.25,
    0.3076923076923077,
    0.6512820512820513,
    0.6,
    0.8571428571428571,
    1.0,
    1.0,
    0.1,
    0.2,
    0.7777777777777778,
];
/// Stage rows: k_s = f(t + c_s·h, y + h·Σ_j a_sj·k_j) over the non-zero a_sj.
const A1: [(usize, f64); 1] = [(0, 0.05260015195876773)];
const A2: [(usize, f64); 2] = [(0, 0.0197250569845379), (1, 0.0591751709536137)];
const A3: [(usize, f64); 2] = [(0, 0.02958758547680685), (2, 0.08876275643042054)];
const A4: [(usize, f64); 3] = [(0, 0.2413651341592667), (2, -0.8845494793282861), (3, 0.924834003261792)];
const A5: [(usize, f64); 3] = [(0, 0.037037037037037035), (3, 0.17082860872947386), (4, 0.12546768756682242)];
const A6: [(usize, f64); 4] =
    [(0, 0.037109375), (3, 0.17025221101954405), (4, 0.06021653898045596), (5, -0.017578125)];
const A7: [(usize, f64); 5] = [
    (0, 0.03709200011850479),
    (3, 0.17038392571223998),
    (4, 0.10726203044637328),
    (5, -0.015319437748624402),
    (6, 0.008273789163814023),
];
const A8: [(usize, f64); 6] = [
    (0, 0.6241109587160757),
    (3, -3.3608926294469414),
    (4, -0.868219346841726),
    (5, 27.59209969944671),
    (6, 20.154067550477894),
    (7, -43.48988418106996),
];
const A9: [(usize, f64); 7] = [
    (0, 0.47766253643826434),
    (3, -2.4881146199716677),
    (4, -0.590290826836843),
    (5, 21.230051448181193),
    (6, 15.279233632882423),
    (7, -33.28821096898486),
    (8, -0.020331201708508627),
];
const A10: [(usize, f64); 8] = [
    (0, -0.9371424300859873),
    (3, 5.186372428844064),
    (4, 1.0914373489967295),
    (5, -8.149787010746927),
    (6, -18.52006565999696),
    (7, 22.739487099350505),
    (8, 2.4936055526796523),
    (9, -3.0467644718982196),
];
const A11: [(usize, f64); 9] = [
    (0, 2.273310147516538),
    (3, -10.53449546673725),
    (4, -2.0008720582248625),
    (5, -17.9589318631188),
    (6, 27.94888452941996),
    (7, -2.8589982771350235),
    (8, -8.87285693353063),
    (9, 12.360567175794303),
    (10, 0.6433927460157636),
];
const A13: [(usize, f64); 8] = [
    (0, 0.056167502283047954),
    (6, 0.25350021021662483),
    (7, -0.2462390374708025),
    (8, -0.12419142326381637),
    (9, 0.15329179827876568),
    (10, 0.00820105229563469),
    (11, 0.007567897660545699),
    (12, -0.008298),
];
const A14: [(usize, f64); 8] = [
    (0, 0.03183464816350214),
    (5, 0.028300909672366776),
    (6, 0.053541988307438566),
    (7, -0.05492374857139099),
    (10, -0.00010834732869724932),
    (11, 0.0003825710908356584),
    (12, -0.00034046500868740456),
    (13, 0.1413124436746325),
];
const A15: [(usize, f64); 8] = [
    (0, -0.42889630158379194),
    (5, -4.697621415361164),
    (6, 7.683421196062599),
    (7, 4.06898981839711),
    (8, 0.3567271874552811),
    (12, -0.0013990241651590145),
    (13, 2.9475147891527724),
    (14, -9.15095847217987),
];
/// 8th-order weights (the solution).
const B: [(usize, f64); 8] = [
    (0, 0.054293734116568765),
    (5, 4.450312892752409),
    (6, 1.8915178993145003),
    (7, -5.801203960010585),
    (8, 0.3111643669578199),
    (9, -0.1521609496625161),
    (10, 0.20136540080403034),
    (11, 0.04471061572777259),
];
/// 5th-order error estimate weights.
const E5: [(usize, f64); 8] = [
    (0, 0.01312004499419488),
    (5, -1.2251564463762044),
    (6, -0.4957589496572502),
    (7, 1.6643771824549864),
    (8, -0.35032884874997366),
    (9, 0.3341791187130175),
    (10, 0.08192320648511571),
    (11, -0.022355307863886294),
];
/// 3rd-order error estimate weights.
const E3: [(usize, f64); 8] = [
    (0, -0.18980075407240762),
    (5, 4.450312892752409),
    (6, 1.8915178993145003),
    (7, -5.801203960010585),
    (8, -0.4226823213237919),
    (9, -0.1521609496625161),
    (10, 0.20136540080403034),
    (11, 0.02265179219836082),
];
/// Dense output: q_2 = h·Σ_j d_0j·k_j.
const D0: [(usize, f64); 12] = [
    (0, -8.428938276109013),
    (5, 0.5667149535193777),
    (6, -3.0689499459498917),
    (7, 2.38466765651207),
    (8, 2.117034582445028),
    (9, -0.871391583777973),
    (10, 2.2404374302607883),
    (11, 0.6315787787694688),
    (12, -0.08899033645133331),
    (13, 18.148505520854727),
    (14, -9.194632392478356),
    (15, -4.436036387594894),
];
/// Dense output: q_3 = h·Σ_j d_1j·k_j.
const D1: [(usize, f64); 12] = [
    (0, 10.427508642579134),
    (5, 242.28349177525817),
    (6, 165.20045171727028),
    (7, -374.5467547226902),
    (8, -22.113666853125306),
    (9, 7.733432668472264),
    (10, -30.674084731089398),
    (11, -9.332130526430229),
    (12, 15.697238121770845),
    (13, -31.139403219565178),
    (14, -9.35292435884448),
    (15, 35.81684148639408),
];
/// Dense output: q_4 = h·Σ_j d_2j·k_j.
const D2: [(usize, f64); 12] = [
    (0, 19.985053242002433),
    (5, -387.0373087493518),
    (6, -189.17813819516758),
    (7, 527.8081592054236),
    (8, -11.57390253995963),
    (9, 6.8812326946963),
    (10, -1.0006050966910838),
    (11, 0.7777137798053443),
    (12, -2.778205752353508),
    (13, -60.19669523126412),
    (14, 84.32040550667716),
    (15, 11.99229113618279),
];
/// Dense output: q_5 = h·Σ_j d_3j·k_j.
const D3: [(usize, f64); 12] = [
    (0, -25.69393346270375),
    (5, -154.18974869023643),
    (6, -231.5293791760455),
    (7, 357.6391179106141),
    (8, 93.40532418362432),
    (9, -37.45832313645163),
    (10, 104.0996495089623),
    (11, 29.8402934266605),
    (12, -43.53345659001114),
    (13, 96.32455395918828),
    (14, -39.17726167561544),
    (15, -149.72683625798564),
];

// Controller (Hairer's DOP853 defaults: no PI term): factor err^(1/8)/0.9, the exponent 1/(order
// of the error estimate + 1); a step shrinks at most by a factor 3 (FAC1 = 0.333) and grows at most
// by a factor 6 (FAC2 = 6).
const CONTROL: Controller = Controller { expo: 1.0 / 8.0, beta: 0.0, facc1: 1.0 / 0.333, facc2: 1.0 / 6.0 };
/// Weight of the 3rd-order estimate in the error norm's denominator (Hairer's 0.01).
const E3_WEIGHT: f64 = 0.01;

/// y + h·Σ a_j·k_j over a stage row; its last term enters by one fused multiply-add (the
/// newest slope is on the serial dependency chain of the stages, the older terms are not).
#[inline(always)]
fn combine<const N: usize, const M: usize>(
    y: &[f64; N],
    h: f64,
    k: &[[f64; N]; 16],
    row: &[(usize, f64); M],
) -> [f64; N] {
    let mut out = [0.0; N];
    let (last, a_last) = row[M - 1];
    for i in 0..N {
        let mut older = 0.0;
        for &(j, a) in &row[..M - 1] {
            older += a * k[j][i];
        }
        out[i] = (h * a_last).mul_add(k[last][i], y[i] + h * older);
    }
    out
}

/// h·Σ w_j·k_j over a weight row.
#[inline(always)]
fn weighted<const N: usize, const M: usize>(h: f64, k: &[[f64; N]; 16], row: &[(usize, f64); M]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        let mut acc = 0.0;
        for &(j, w) in row {
            acc += w * k[j][i];
        }
        out[i] = h * acc;
    }
    out
}

/// Adaptive Dormand–Prince 8(5,3) stepper of dimension N (see the [module docs](self) and
/// [`EmbeddedRk`]).
///
/// * Error norm (Hairer's): with sᵢ = atol + rtol·max(|y_old,i|, |y_new,i|), the 5th- and
///   3rd-order estimates e₅, e₃ give err = h·Σ(e₅ᵢ/sᵢ)² / √(N·Σ((e₅ᵢ/sᵢ)² + 0.01(e₃ᵢ/sᵢ)²));
///   a step is accepted when err ≤ 1 and advanced with the 8th-order solution.
/// * Step size: factor err^(1/8)/0.9 bounded to [1/6, 3] (growth ≤ 6, shrink ≤ 3), no increase
///   right after a rejection.
/// * Dense output: the segment is the cubic Hermite interpolant of the step until
///   [`densify`](super::Stepper::densify) completes it to 7th order; `truncate` inside a step
///   that was not densified is refused, so an event is never located on the cubic.
pub type Dop853<const N: usize> = EmbeddedRk<N, Dp853<N>>;

/// The Dormand–Prince 8(5,3) method with its 7th-order dense output: the method of [`Dop853`].
/// It keeps the last accepted step's stages for [`densify`](RkScheme::densify).
#[derive(Clone, Debug)]
pub struct Dp853<const N: usize> {
    /// Stages of the last accepted step (k₀ … k₁₂, then the dense stages).
    k: [[f64; N]; 16],
    /// Whether the step's segment is of the method's order (always after a restart: a point is
    /// exact).
    dense_done: bool,
}

impl<const N: usize> Default for Dp853<N> {
    fn default() -> Self {
        Self { k: [[0.0; N]; 16], dense_done: true }
    }
}

impl<const N: usize> RkScheme<N> for Dp853<N> {
    const SPEC: Spec = Spec { order: 8, dense_order: 7, control: CONTROL };

    /// 11 evaluations; f at the new point (k₁₂) only once the step is accepted.
    #[inline(always)]
    fn attempt<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, at: Trial<N>, stats: &mut Stats) -> Outcome<N> {
        let Trial { t, t_new, hs, y, f, .. } = at;
        let mut k = [[0.0; N]; 16];
        k[0] = *f;
        sys.rhs(t + C[1] * hs, &combine(y, hs, &k, &A1), &mut k[1]);
        sys.rhs(t + C[2] * hs, &combine(y, hs, &k, &A2), &mut k[2]);
        sys.rhs(t + C[3] * hs, &combine(y, hs, &k, &A3), &mut k[3]);
        sys.rhs(t + C[4] * hs, &combine(y, hs, &k, &A4), &mut k[4]);
        sys.rhs(t + C[5] * hs, &combine(y, hs, &k, &A5), &mut k[5]);
        sys.rhs(t + C[6] * hs, &combine(y, hs, &k, &A6), &mut k[6]);
        sys.rhs(t + C[7] * hs, &combine(y, hs, &k, &A7), &mut k[7]);
        sys.rhs(t + C[8] * hs, &combine(y, hs, &k, &A8), &mut k[8]);
        sys.rhs(t + C[9] * hs, &combine(y, hs, &k, &A9), &mut k[9]);
        sys.rhs(t + C[10] * hs, &combine(y, hs, &k, &A10), &mut k[10]);
        sys.rhs(t_new, &combine(y, hs, &k, &A11), &mut k[11]);
        stats.rhs_evals += 11;
        let yn = combine(y, hs, &k, &B);

        // Hairer's norm, squared: err² = h²·s₅² / (N·(s₅ + 0.01·s₃)) with s₃, s₅ the sums
        // of squared scaled estimates; `probe` is NaN iff some y_new is not finite.
        let e5 = weighted(1.0, &k, &E5);
        let e3 = weighted(1.0, &k, &E3);
        let sc = at.error_scales(sys, &yn);
        let (mut r5, mut r3, mut probe) = ([0.0; N], [0.0; N], 0.0);
        for i in 0..N {
            let inv_s = 1.0 / sc[i];
            r5[i] = (e5[i] * inv_s).powi(2);
            r3[i] = (e3[i] * inv_s).powi(2);
            probe += yn[i] * 0.0;
        }
        let (s5, s3) = (pairwise_sum(&r5), pairwise_sum(&r3));
        // both sums 0 → err = 0 (max: a 0 denominator becomes the smallest positive number)
        let denom = (N as f64 * E3_WEIGHT.mul_add(s3, s5)).max(f64::MIN_POSITIVE);
        let err2 = (hs * s5).powi(2) / denom + probe;
        if err2 <= 1.0 {
            sys.rhs(t_new, &yn, &mut k[12]);
            stats.rhs_evals += 1;
            let seg = DenseSegment::hermite(t, t_new, hs, y, &yn, &k[0], &k[12], &[0.0; N]);
            self.k = k;
            self.dense_done = false;
            return Outcome::Accepted { err2, y: yn, f: k[12], seg };
        }
        Outcome::Rejected { err2 }
    }

    #[inline]
    fn forget_step(&mut self) {
        self.dense_done = true;
    }

    fn densify<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, seg: &mut DenseSegment<N>, stats: &mut Stats) {
        if self.dense_done {
            return;
        }
        let (t0, y0) = (seg.t0(), *seg.y0());
        let h = seg.t1() - t0;
        let k = &mut self.k;
        sys.rhs(t0 + C[13] * h, &combine(&y0, h, k, &A13), &mut k[13]);
        sys.rhs(t0 + C[14] * h, &combine(&y0, h, k, &A14), &mut k[14]);
        sys.rhs(t0 + C[15] * h, &combine(&y0, h, k, &A15), &mut k[15]);
        stats.rhs_evals += 3;
        stats.dense_extensions += 1;
        let q = [weighted(h, k, &D0), weighted(h, k, &D1), weighted(h, k, &D2), weighted(h, k, &D3)];
        seg.set_high_order(q);
        self.dense_done = true;
    }

    fn check_cut(&self, seg: &DenseSegment<N>, t_cut: f64, t: f64) -> Result<()> {
        if !self.dense_done && t_cut != seg.t0() && t_cut != t {
            return Err(Error::invalid(
                "t_cut",
                "inside a DOP853 step whose dense output was not completed: call densify first",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::test_systems::{
        adaptive, dense_errors, exercise, fixed_step_orders, max_abs_diff, run_to, Oscillator,
    };
    use crate::ode::{Dopri5, FnSystem, Stepper};

    fn dense_row<const M: usize>(row: &[(usize, f64); M]) -> [f64; 16] {
        let mut out = [0.0; 16];
        for &(j, a) in row {
            out[j] = a;
        }
        out
    }

    /// The tableau as typed: every stage row sums to its node (Σⱼ aₛⱼ = cₛ), the weights meet
    /// the quadrature conditions Σ bⱼ cⱼ^q = 1/(q+1) up to q = 7 (order 8), and both error
    /// estimates vanish on polynomials of their orders (Σ eⱼ cⱼ^q = 0: q ≤ 4 for the 5th-order,
    /// q ≤ 2 for the 3rd-order one).
    #[test]
    fn tableau_satisfies_order_conditions() {
        let rows: [(usize, [f64; 16]); 14] = [
            (1, dense_row(&A1)),
            (2, dense_row(&A2)),
            (3, dense_row(&A3)),
            (4, dense_row(&A4)),
            (5, dense_row(&A5)),
            (6, dense_row(&A6)),
            (7, dense_row(&A7)),
            (8, dense_row(&A8)),
            (9, dense_row(&A9)),
            (10, dense_row(&A10)),
            (11, dense_row(&A11)),
            (13, dense_row(&A13)),
            (14, dense_row(&A14)),
            (15, dense_row(&A15)),
        ];
        for (s, a) in rows {
            let sum: f64 = a.iter().sum();
            assert!((sum - C[s]).abs() < 1e-13, "row {s}: Σa = {sum}, c = {}", C[s]);
            assert!(a[s..].iter().all(|&x| x == 0.0), "row {s} is not explicit");
        }
        let b = dense_row(&B);
        for q in 0..8 {
            let s: f64 = (0..12).map(|j| b[j] * C[j].powi(q)).sum();
            assert!((s - 1.0 / (q as f64 + 1.0)).abs() < 1e-13, "q = {q}: {s}");
        }
        for (e, max_q) in [(dense_row(&E5), 4), (dense_row(&E3), 2)] {
            for q in 0..=max_q {
                let s: f64 = (0..12).map(|j| e[j] * C[j].powi(q)).sum();
                assert!(s.abs() < 1e-12, "Σ e c^{q} = {s}");
            }
        }
    }

    /// Fixed steps h = 1/2 … 1/8 on the oscillator to t = 4: halving h divides the global
    /// error by ≈ 2⁸ (observed order 8 ± 0.5). The completed dense output at mid-step is of
    /// 7th order locally, so its observed order must exceed 6.5 — a wrong dense coefficient
    /// drops it to the cubic Hermite's 4.
    #[test]
    fn order_eight_with_fixed_steps() {
        for (p, pd) in fixed_step_orders::<Dp853<2>>(1..4, 4.0) {
            assert!((p - 8.0).abs() < 0.5, "observed order {p}");
            assert!(pd > 6.5, "observed dense-output order {pd}");
        }
    }

    /// Dense output inside the steps of an adaptive run (rtol = atol = 1e-10): once densified,
    /// its error is of the size of the step-end errors, far below the cubic Hermite's of the
    /// undensified step.
    #[test]
    fn dense_output_accuracy_and_end_points() {
        let tol = 1e-10;
        let (node_err, cubic_err, dense_err) = dense_errors::<Dp853<2>>(tol);
        assert!(dense_err <= 10.0 * node_err.max(tol), "{dense_err:e} vs {node_err:e}");
        assert!(cubic_err > 100.0 * dense_err, "the densified output must be far better than the cubic");
    }

    /// `truncate` inside a step that was not densified is refused (an event is never located on
    /// the cubic); at its ends it is not; `densify` twice costs nothing more.
    #[test]
    fn truncate_needs_the_dense_output() {
        let mut st = adaptive::<2, Dp853<2>>(1e-10, 1e-10);
        st.reset(&Oscillator, 0.0, &[1.0, 0.0]);
        st.step(&Oscillator, 10.0).unwrap();
        let (t0, t1) = (st.t_prev(), st.t());
        assert!(matches!(st.clone().truncate(0.5 * (t0 + t1)), Err(Error::InvalidInput { .. })));
        assert!(st.clone().truncate(t0).is_ok() && st.clone().truncate(t1).is_ok());
        st.densify(&Oscillator);
        let before = st.stats();
        st.densify(&Oscillator);
        assert_eq!(st.stats(), before);
        st.truncate(0.5 * (t0 + t1)).unwrap();
    }

    /// The counters against a call counter, on a nonlinear run with time events, resets,
    /// truncations (densified) continued without reset, and rejections forced by a far too
    /// large imposed step: 11 evaluations per attempt, 1 more per accepted step, 1 per
    /// restart and initial step, 3 per densified step.
    #[test]
    fn stats_count_every_rhs_evaluation() {
        let (s, calls) = exercise::<Dp853<2>>(50.0);
        assert_eq!((s.initial_steps, s.restarts, s.dense_extensions), (1, 1 + 6 + 2, 2));
        assert_eq!(s.rhs_evals, 11 * (s.steps + s.rejected) + s.steps + s.restarts + s.initial_steps + 3 * 2);
        assert_eq!(s.rhs_evals, calls);
    }

    /// At the tolerance the gear models use (rtol 1e-8) on a forced, damped oscillator, DOP853
    /// is at least as accurate as DOPRI5 with at most 60 % of its evaluations (why it exists).
    #[test]
    fn fewer_evaluations_than_dopri5_at_the_same_tolerance() {
        let sys = FnSystem(|t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[1];
            dy[1] = -y[0] - 0.05 * y[1] + 0.3 * (1.3 * t).cos();
        });
        let reference = {
            let mut st = adaptive::<2, Dp853<2>>(1e-14, 1e-16);
            run_to(&mut st, &sys, [1.0, 0.0], 50.0);
            *st.y()
        };
        let mut a = adaptive::<2, Dp853<2>>(1e-8, 1e-10);
        run_to(&mut a, &sys, [1.0, 0.0], 50.0);
        let mut b: Dopri5<2> = adaptive(1e-8, 1e-10);
        run_to(&mut b, &sys, [1.0, 0.0], 50.0);
        let (ea, eb) = (max_abs_diff(a.y(), &reference), max_abs_diff(b.y(), &reference));
        let (na, nb) = (a.stats().rhs_evals, b.stats().rhs_evals);
        eprintln!("DOP853 {na} evaluations, error {ea:e}; DOPRI5 {nb}, error {eb:e}");
        assert!(ea <= eb && (na as f64) <= 0.6 * nb as f64);
    }
}
