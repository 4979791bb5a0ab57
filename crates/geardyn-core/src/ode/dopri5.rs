//! Dormand–Prince 5(4) with Hairer's 4th-order dense output and PI step-size control.
//!
//! Coefficients: J. R. Dormand & P. J. Prince, "A family of embedded Runge–Kutta formulae",
//! J. Comput. Appl. Math. 6 (1980); dense output and controller: E. Hairer, S. P. Nørsett,
//! G. Wanner, "Solving Ordinary Differential Equations I", 2nd ed., §II.4–II.6 (code DOPRI5).
//!
//! The method is FSAL: the 7th stage is f at the new point, which is the 1st stage of the next
//! step, so an attempt costs 6 RHS evaluations, accepted or not.

#![allow(clippy::needless_range_loop)] // fixed-size arrays, several operands per index

use super::{
    adaptive::{Controller, EmbeddedRk, Outcome, RkScheme, Spec, Trial},
    pairwise_sum, DenseSegment, OdeSystem, Stats,
};

// Nodes.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
// Stage coefficients a_ij.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights (= 7th stage row, a72 = 0, b7 = 0).
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights e = b − b̂ (5th minus embedded 4th order), e2 = 0.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Hairer's contd5 correction term), d2 = 0.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// PI controller (Hairer's DOPRI5 defaults): β = 0.04, exponent 0.2 − 0.75β, a step shrinks at most
// by a factor 5 (FAC1 = 0.2) and grows at most by a factor 10 (FAC2 = 10).
const BETA: f64 = 0.04;
const CONTROL: Controller =
    Controller { expo: 0.2 - BETA * 0.75, beta: BETA, facc1: 1.0 / 0.2, facc2: 1.0 / 10.0 };

/// Adaptive Dormand–Prince 5(4) stepper of dimension N (see the [module docs](super) and
/// [`EmbeddedRk`]).
///
/// * Error norm: RMS over i of errᵢ / (atol + rtol·max(|y_old,i|, |y_new,i|)); a step is
///   accepted when it is ≤ 1 and advanced with the 5th-order solution.
/// * Step size: Hairer's PI controller (β = 0.04, exponent 0.2 − 0.75β, safety 0.9, factor in
///   [0.2, 10], no increase right after a rejection); non-finite trial results shrink the step
///   by 5.
pub type Dopri5<const N: usize> = EmbeddedRk<N, Dp54>;

/// The Dormand–Prince 5(4) pair with Hairer's dense output: the method of [`Dopri5`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Dp54;

impl<const N: usize> RkScheme<N> for Dp54 {
    const SPEC: Spec = Spec { order: 5, dense_order: 4, control: CONTROL };

    #[inline(always)]
    fn attempt<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, at: Trial<N>, stats: &mut Stats) -> Outcome<N> {
        let Trial { t, t_new, hs, y, f: k1, .. } = at;
        let mut yt = [0.0; N];
        let (mut k2, mut k3, mut k4, mut k5, mut k6, mut k7) =
            ([0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N]);
        for i in 0..N {
            yt[i] = y[i] + hs * (A21 * k1[i]);
        }
        sys.rhs(t + C2 * hs, &yt, &mut k2);
        // Each stage's newest slope enters last, by one fused multiply-add: the stages form the
        // integrator's serial dependency chain, so the older terms are summed off it.
        for i in 0..N {
            yt[i] = (hs * A32).mul_add(k2[i], y[i] + hs * (A31 * k1[i]));
        }
        sys.rhs(t + C3 * hs, &yt, &mut k3);
        for i in 0..N {
            yt[i] = (hs * A43).mul_add(k3[i], y[i] + hs * (A41 * k1[i] + A42 * k2[i]));
        }
        sys.rhs(t + C4 * hs, &yt, &mut k4);
        for i in 0..N {
            yt[i] = (hs * A54).mul_add(k4[i], y[i] + hs * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i]));
        }
        sys.rhs(t + C5 * hs, &yt, &mut k5);
        for i in 0..N {
            let older = A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i];
            yt[i] = (hs * A65).mul_add(k5[i], y[i] + hs * older);
        }
        sys.rhs(t_new, &yt, &mut k6);
        let mut yn = [0.0; N];
        for i in 0..N {
            let older = A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i];
            yn[i] = (hs * A76).mul_add(k6[i], y[i] + hs * older);
        }
        sys.rhs(t_new, &yn, &mut k7);
        stats.rhs_evals += 6;

        // Squared RMS error norm (its square root is never needed on the accepting path);
        // `probe` is NaN iff some y_new is not finite (a non-finite stage derivative shows
        // up in the error terms or in y_new, so an accepted k7 is finite).
        let sc = at.error_scales(sys, &yn);
        let (mut r2, mut probe) = ([0.0; N], 0.0);
        for i in 0..N {
            let ei = hs * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let r = ei / sc[i];
            r2[i] = r * r;
            probe += yn[i] * 0.0;
        }
        let err2 = pairwise_sum(&r2) / N as f64 + probe;
        if err2 <= 1.0 {
            let mut q2 = [0.0; N];
            for i in 0..N {
                q2[i] = hs * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            }
            let seg = DenseSegment::hermite(t, t_new, hs, y, &yn, k1, &k7, &q2);
            return Outcome::Accepted { err2, y: yn, f: k7, seg };
        }
        Outcome::Rejected { err2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::test_systems::{dense_errors, exercise, fixed_step_orders};

    #[test]
    fn tableau_satisfies_order_conditions() {
        let c = [0.0, C2, C3, C4, C5, 1.0, 1.0];
        let a: [&[f64]; 7] = [
            &[],
            &[A21],
            &[A31, A32],
            &[A41, A42, A43],
            &[A51, A52, A53, A54],
            &[A61, A62, A63, A64, A65],
            &[A71, 0.0, A73, A74, A75, A76],
        ];
        for i in 1..7 {
            let s: f64 = a[i].iter().sum();
            assert!((s - c[i]).abs() < 1e-14, "row {i}: Σa = {s}, c = {}", c[i]);
        }
        let b = [A71, 0.0, A73, A74, A75, A76, 0.0];
        for q in 0..5 {
            // Σ b_i c_i^q = 1/(q+1) (bushy-tree conditions up to order 5)
            let s: f64 = (0..7).map(|i| b[i] * c[i].powi(q)).sum();
            assert!((s - 1.0 / (q as f64 + 1.0)).abs() < 1e-14, "q = {q}: {s}");
        }
        let e = [E1, 0.0, E3, E4, E5, E6, E7];
        let d = [D1, 0.0, D3, D4, D5, D6, D7];
        // The embedded 4th-order weights b̂ = b − e are consistent (Σ b̂ = 1, Σ b̂ c = 1/2 ...).
        for q in 0..4 {
            let s: f64 = (0..7).map(|i| e[i] * c[i].powi(q)).sum();
            assert!(s.abs() < 1e-14, "Σ e c^{q} = {s}");
        }
        // The quartic correction vanishes when f is constant (the Hermite part is then exact).
        let s: f64 = d.iter().sum();
        assert!(s.abs() < 1e-13, "Σ d = {s}");
    }

    /// Fixed steps h = 1/8 … 1/64 on the oscillator to t = 2: halving h divides the global
    /// error by ≈ 2⁵ (observed order within 5 ± 0.4; the asymptotic regime is reached already).
    /// The dense output at mid-step has local error O(h⁵), so its global error is O(h⁵) too;
    /// a wrong dense coefficient would drop it to the Hermite O(h⁴).
    #[test]
    fn order_five_with_fixed_steps() {
        for (p, pd) in fixed_step_orders::<Dp54>(3..7, 2.0) {
            assert!((p - 5.0).abs() < 0.4, "observed order {p}");
            assert!(pd > 4.6, "observed dense-output order {pd}");
        }
    }

    /// Dense output inside the steps of an adaptive run (rtol = atol = 1e-8) on the oscillator:
    /// complete with the step (`densify` changes nothing), its error is of the size of the
    /// step-end errors, ≤ 10·rtol.
    #[test]
    fn dense_output_accuracy_and_end_points() {
        let tol = 1e-8;
        let (node_err, before_err, dense_err) = dense_errors::<Dp54>(tol);
        assert!(dense_err <= 10.0 * tol, "{dense_err:e}");
        assert!(dense_err <= 10.0 * node_err.max(tol), "{dense_err:e} vs {node_err:e}");
        assert!(before_err <= dense_err);
    }

    /// Stats identity with FSAL: every attempt costs 6 evaluations, every restart 1, the initial
    /// step heuristic 1 (once: the proposal survives resets), `densify` none. Checked against a
    /// call counter on a nonlinear run with time events, resets, truncates continued without
    /// reset, and rejections.
    #[test]
    fn stats_count_every_rhs_evaluation() {
        let (s, calls) = exercise::<Dp54>(5.0);
        assert_eq!((s.initial_steps, s.restarts, s.dense_extensions), (1, 1 + 6 + 2, 0));
        assert_eq!(s.rhs_evals, 6 * (s.steps + s.rejected) + s.restarts + s.initial_steps);
        assert_eq!(s.rhs_evals, calls);
    }
}

#[cfg(test)]
mod bench {
    use super::*;
    use crate::ode::events::linear_crossing;
    use crate::ode::{Limits, Stepper, Tolerances};

    /// A gear-like 6-state system: two torsional DOF with backlash (dead zone) and a
    /// time-varying mesh stiffness, plus a bearing DOF. Cheap RHS, as in the target use.
    struct GearLike {
        contact: bool,
    }
    impl OdeSystem<6> for GearLike {
        #[inline]
        fn rhs(&self, t: f64, y: &[f64; 6], dy: &mut [f64; 6]) {
            let x = y[0] - y[2] - y[4];
            let k = 1.0 + 0.2 * (1.3 * t).cos();
            let fm = if self.contact { k * (x - 1.0) } else { 0.0 };
            dy[0] = y[1];
            dy[1] = -0.05 * y[1] - fm + 0.1 + 0.05 * (1.3 * t).sin();
            dy[2] = y[3];
            dy[3] = -0.05 * y[3] + fm;
            dy[4] = y[5];
            dy[5] = -0.02 * y[5] - 0.5 * y[4] + 0.3 * fm;
        }
    }

    /// `cargo test -p geardyn-core --release ode::dopri5::bench -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn throughput() {
        let mut sys = GearLike { contact: true };
        let mut st = Dopri5::<6>::new(Tolerances::new(1e-8, 1e-10).unwrap(), Limits::default()).unwrap();
        let y0 = [1.2, 0.0, 0.0, 0.0, 0.0, 0.0];
        st.reset(&sys, 0.0, &y0);
        let period = 2.0 * std::f64::consts::PI / 1.3;
        let w = [1.0, 0.0, -1.0, 0.0, -1.0, 0.0];
        let start = std::time::Instant::now();
        let mut events = 0u64;
        let n_periods = 100_000;
        for p in 1..=n_periods {
            let tp = p as f64 * period;
            while st.t() < tp {
                st.step(&sys, tp).unwrap();
                // contact: x − 1 > 0 inside; free: x − 1 < 0 inside
                if let Some(tc) = linear_crossing(&st, &w, -1.0, sys.contact, 4) {
                    st.truncate(tc).unwrap();
                    sys.contact = !sys.contact;
                    let y = *st.y();
                    st.reset(&sys, tc, &y);
                    events += 1;
                }
            }
        }
        let el = start.elapsed().as_secs_f64();
        let s = st.stats();
        eprintln!(
            "{n_periods} periods, {events} events: {s:?} in {el:.3} s = {:.0} ns/step",
            el * 1e9 / s.steps as f64
        );
    }
}
