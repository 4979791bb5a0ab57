//! Largest Lyapunov exponent from two nearby trajectories (Benettin et al. 1976 with
//! renormalisation), both integrated event-exactly: each crosses its own contact surfaces
//! and stiffness jumps, so the estimate needs no linearisation across impacts. Issue 6
//! replaces it by the saltation-corrected tangent flow.

use crate::error::Result;
use crate::model::simulate::{simulate, Options};
use crate::model::{Form, GearModel, System};
use crate::ode::OdeSystem;

/// λ1 per mesh period (natural log) over `periods` periods from `y0`, separation renormalised
/// to `d0` (Euclidean, dimensionless state) after every period.
pub fn largest_two_trajectory<const N: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64; N],
    start_period: u64,
    periods: u64,
    d0: f64,
    sim: &Options,
) -> Result<f64>
where
    for<'a> GearModel<'a, F>: OdeSystem<N>,
{
    let mut ma = GearModel::<F>::new(system, omega)?;
    let mut mb = GearModel::<F>::new(system, omega)?;
    let mut y = *y0;
    let mut z = *y0;
    for (i, v) in z.iter_mut().enumerate() {
        *v += d0 * if i % 2 == 0 { 1.0 } else { -1.0 } / (N as f64).sqrt();
    }
    let mut sum = 0.0;
    for n in 0..periods {
        let opts = Options {
            transient: 0,
            periods: 1,
            samples_per_period: 0,
            start_period: start_period + n,
            record_events: false,
            energy: false,
            ..*sim
        };
        let ya = simulate(&mut ma, &y, &opts)?.final_state;
        let zb = simulate(&mut mb, &z, &opts)?.final_state;
        let mut d2 = 0.0;
        for i in 0..N {
            y[i] = ya[i];
            d2 += (zb[i] - ya[i]).powi(2);
        }
        let d = d2.sqrt().max(1e-300);
        sum += (d / d0).ln();
        for i in 0..N {
            z[i] = y[i] + (zb[i] - y[i]) * (d0 / d);
        }
    }
    Ok(sum / periods as f64)
}
