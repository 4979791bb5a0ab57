//! Model tests against exact references (docs/model.md §4–5; docs/dynamics.md, Verification).

use super::simulate::{simulate, EventKind, Method, Options};
use super::*;
use crate::mesh::{ConstantStiffness, Mesh, RectangularStiffness, Stiffness};

use crate::testing::params;

fn constant_mesh(k: f64) -> Mesh {
    Mesh::new(Stiffness::Constant(ConstantStiffness(k)), None).unwrap()
}

fn tight() -> Method {
    Method::Dopri5 { rtol: 1e-12, atol: 1e-14 }
}

/// Time separated and time in back contact over [0, t] of the free undamped dead-zone oscillator
/// (b = 1, k = 1) released at rest from x = A in drive contact: x − 1 = (A − 1) cos τ until the
/// contact loss at π/2, then, with v = A − 1 and d = 2/v the flight across the gap, a cycle of
/// period 2π + 2d: separated [0, d), back contact [d, d + π), separated [d + π, 2d + π), drive
/// contact [2d + π, 2d + 2π) from the loss.
fn dead_zone_mode_times(amp: f64, t: f64) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let d = 2.0 / (amp - 1.0);
    let s = t - 0.5 * pi;
    if s <= 0.0 {
        return (0.0, 0.0);
    }
    let cycle = 2.0 * pi + 2.0 * d;
    let k = (s / cycle).floor();
    let r = s - k * cycle;
    let separated = 2.0 * d * k + r.clamp(0.0, d) + (r - d - pi).clamp(0.0, d);
    let back = pi * k + (r - d).clamp(0.0, pi);
    (separated, back)
}

/// Free undamped dead-zone oscillator: period 2π + 4b/(A − b), and the exact time fractions
/// separated and in back contact of its record.
#[test]
fn dead_zone_oscillator_period() {
    let p = params(0.0, 0.0, 0.0);
    let mesh = constant_mesh(1.0);
    let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
    let omega = 0.7;
    let mut m = GearModel::<Torsional>::new(&sys_m, omega).unwrap();
    let amp = 3.0;
    let periods = 40;
    let opts = Options { periods, method: tight(), record_events: true, ..Options::default() };
    let out = simulate(&mut m, &[amp, 0.0], &opts).unwrap();
    let losses: Vec<f64> = out
        .event_time
        .iter()
        .zip(&out.event_kind)
        .filter(|(_, &k)| k == EventKind::ContactLoss as u8)
        .map(|(t, _)| *t)
        .collect();
    assert!(losses.len() >= 5, "{losses:?}");
    let exact = std::f64::consts::TAU + 4.0 * 1.0 / (amp - 1.0);
    for w in losses.windows(2) {
        assert!(((w[1] - w[0]) - exact).abs() < 1e-9, "{} vs {exact}", w[1] - w[0]);
    }
    // the first contact loss at π/2 exactly (x − b = (A − b) cos τ)
    assert!((losses[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-10);
    // The record (no transient) is 40 mesh periods of 2π/Ω, not a whole number of cycles: its
    // exact separated and back-contact fractions from the closed form (over whole cycles they
    // would be (4b/(A − b)) / (2π + 4b/(A − b)) = 1/(π + 1) and π/(2π + 2), 8.6e-4 off here).
    // Tolerance 1e-10: the 172 events of the record (43 cycles) are each located to ~1e-11 in τ
    // (Brent to 1e-12, the state to rtol 1e-12; the losses are asserted to 1e-9 a cycle above),
    // so the separated time, 86 flights each bounded by two events, is within ~2e-9 of exact,
    // 5e-12 of the 359-long record (observed 4.5e-12).
    let record = periods as f64 * std::f64::consts::TAU / omega;
    let (separated, back) = dead_zone_mode_times(amp, record);
    let (sep_exact, back_exact) = (separated / record, back / record);
    let (sep, back) = (out.disengagement_ratio(), out.back_side_ratio());
    assert!((sep - sep_exact).abs() < 1e-10, "separated {sep} vs {sep_exact}");
    assert!((back - back_exact).abs() < 1e-10, "back contact {back} vs {back_exact}");
}

/// Always in contact, constant stiffness, TE forcing: Z = δ − b obeys
/// Z'' + cZ' + Z = W + AΩ² cos Ωτ, so max/min Z = W ± AΩ²/√((1 − Ω²)² + (cΩ)²).
fn linear_amplitude(omega: f64, amp: f64, c: f64) -> f64 {
    amp * omega * omega / ((1.0 - omega * omega).powi(2) + (c * omega).powi(2)).sqrt()
}

#[test]
fn linear_steady_amplitude_matches_closed_form() {
    let (w, a, c) = (1.0, 0.1, 0.1);
    let p = params(w, c, a);
    let mesh = constant_mesh(1.0);
    for omega in [0.5, 0.9, 1.3] {
        let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
        let mut m = GearModel::<Torsional>::new(&sys_m, omega).unwrap();
        let opts = Options {
            transient: 400,
            periods: 1,
            samples_per_period: 2000,
            method: tight(),
            ..Options::default()
        };
        let out = simulate(&mut m, &[w + 1.0, 0.0], &opts).unwrap();
        let deltas: Vec<f64> = out.sample_obs.chunks(super::simulate::N_OBS).map(|o| o[0]).collect();
        let max = deltas.iter().cloned().fold(f64::MIN, f64::max) - 1.0 - w;
        let min = deltas.iter().cloned().fold(f64::MAX, f64::min) - 1.0 - w;
        let r = linear_amplitude(omega, a, c);
        // sampled extremes: 2000 samples/period put the sample within (π/2000)²/2 of the peak
        assert!((0.5 * (max - min) - r).abs() < 2e-6 * r, "Ω={omega}: {} vs {r}", 0.5 * (max - min));
        assert_eq!(out.disengagement_ratio(), 0.0);
    }
}

/// The signal statistics of the linear steady state Z = W + R cos(Ωτ − φ) (δ = b + Z, b = 1):
/// mean deviation 0, mean square R²/2, peak-to-peak 2R, peak force W + R√(1 + (cΩ)²) (the
/// force Z + cZ'), all without samples.
#[test]
fn signal_statistics_of_the_linear_steady_state() {
    let (w, a, c) = (1.0, 0.1, 0.1);
    let sys_m = System::new(params(w, c, a), constant_mesh(1.0)).unwrap();
    for omega in [0.5, 1.3] {
        let mut m = GearModel::<Torsional>::new(&sys_m, omega).unwrap();
        let opts =
            Options { transient: 400, periods: 7, signal: true, method: tight(), ..Options::default() };
        let s = simulate(&mut m, &[w + 1.0, 0.0], &opts).unwrap().signal.unwrap();
        let r = linear_amplitude(omega, a, c);
        assert_eq!(s.centre, 1.0 + w);
        assert!(s.mean_dev.abs() < 1e-9 * r, "Ω={omega}: {s:?}");
        assert!((s.mean_square_dev - 0.5 * r * r).abs() < 1e-9 * r * r, "Ω={omega}: {s:?}");
        // extremes over the step ends and Gauss nodes: within (h Ω)²/8 · R of the true peak
        assert!(((s.delta_max - s.delta_min) - 2.0 * r).abs() < 1e-4 * r, "Ω={omega}: {s:?}");
        let f = w + r * (1.0 + (c * omega).powi(2)).sqrt();
        assert!((s.force_max - f).abs() < 1e-4 * r, "Ω={omega}: {} vs {f}", s.force_max);
    }
    let plain = Options { transient: 1, periods: 1, ..Options::default() };
    let mut m = GearModel::<Torsional>::new(&sys_m, 0.5).unwrap();
    assert!(simulate(&mut m, &[w + 1.0, 0.0], &plain).unwrap().signal.is_none());
}

#[test]
fn separation_onset_at_the_exact_frequency() {
    let (w, a, c) = (0.5, 0.1, 0.1);
    let p = params(w, c, a);
    let mesh = constant_mesh(1.0);
    // AΩ²/√((1 − Ω²)² + (cΩ)²) = W: bisect the exact onset below resonance
    let (mut lo, mut hi) = (0.3, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if linear_amplitude(mid, a, c) < w {
            lo = mid
        } else {
            hi = mid
        }
    }
    let onset = 0.5 * (lo + hi);
    // Start on the linear steady state Z = W + R cos(Ωτ − φ): near resonance an impacting
    // attractor coexists with it (the softening backlash nonlinearity), and we test the onset
    // of separation along the non-impacting branch.
    let run = |omega: f64| {
        let r = linear_amplitude(omega, a, c);
        let phi = (c * omega).atan2(1.0 - omega * omega);
        let y0 = [w + r * phi.cos() + 1.0 + a, r * omega * phi.sin()];
        let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
        let mut m = GearModel::<Torsional>::new(&sys_m, omega).unwrap();
        let opts = Options { transient: 100, periods: 50, method: tight(), ..Options::default() };
        simulate(&mut m, &y0, &opts).unwrap().disengagement_ratio()
    };
    assert_eq!(run(onset - 1e-4), 0.0);
    assert!(run(onset + 1e-4) > 0.0);
}

/// 2×2 transition matrix of z'' + c z' + k z = 0 over time h (underdamped), closed form.
fn transition(k: f64, c: f64, h: f64) -> [[f64; 2]; 2] {
    let wd = (k - 0.25 * c * c).sqrt();
    let e = (-0.5 * c * h).exp();
    let (s, co) = (wd * h).sin_cos();
    [[e * (co + 0.5 * c * s / wd), e * s / wd], [-e * k * s / wd, e * (co - 0.5 * c * s / wd)]]
}

fn matmul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let mut r = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    r
}

/// Rectangular-wave TVMS, always in contact: the period map is affine, so its matrix is the
/// difference of the maps of two states, and must equal the product of the closed-form
/// transition matrices of the two constant-stiffness intervals.
#[test]
fn rectangular_wave_monodromy_matches_closed_form() {
    let (kd, ks, frac, c, omega) = (1.25, 0.8, 0.6, 0.05, 1.7);
    let p = params(20.0, c, 0.0);
    let mesh =
        Mesh::new(Stiffness::Rectangular(RectangularStiffness::new(kd, ks, frac).unwrap()), None).unwrap();
    let map = |y: [f64; 2]| -> [f64; 2] {
        let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
        let mut m = GearModel::<Torsional>::new(&sys_m, omega).unwrap();
        let out =
            simulate(&mut m, &y, &Options { periods: 1, method: tight(), ..Options::default() }).unwrap();
        assert_eq!(out.disengagement_ratio(), 0.0);
        [out.final_state[0], out.final_state[1]]
    };
    let base = [25.0, 0.0];
    let p0 = map(base);
    let e0 = map([base[0] + 1.0, base[1]]);
    let e1 = map([base[0], base[1] + 1.0]);
    let numeric = [[e0[0] - p0[0], e1[0] - p0[0]], [e0[1] - p0[1], e1[1] - p0[1]]];
    let period = std::f64::consts::TAU / omega;
    let exact = matmul(transition(ks, c, (1.0 - frac) * period), transition(kd, c, frac * period));
    for i in 0..2 {
        for j in 0..2 {
            assert!((numeric[i][j] - exact[i][j]).abs() < 1e-9, "{numeric:?} vs {exact:?}");
        }
    }
}

fn rect_mesh() -> Mesh {
    crate::testing::rectangular_mesh(1.2, 0.8, 0.6)
}

/// Work balance: Δ(kinetic + bearing energy) = inputs − dissipations, through impacts, with
/// the mesh damping in contact only and in every mode (then it dissipates while separated too).
#[test]
fn work_balance_through_impacts() {
    for mode in MeshDamping::ALL {
        let mut p = params(0.1, 0.1, 0.15);
        p.preload = [0.01, 0.02];
        p.mesh_damping_mode = mode;
        let sys_m = System::new(p, rect_mesh()).unwrap();
        let mut m = GearModel::<Bearing3>::new(&sys_m, 0.95).unwrap();
        let opts =
            Options { transient: 50, periods: 20, energy: true, method: tight(), ..Options::default() };
        let out = simulate(&mut m, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &opts).unwrap();
        assert_work_balance(&out, mode);
    }
    // with friction (σ = 0 separated: the damping force there does no friction work)
    let mut sys = friction_system();
    sys.params.mesh_damping_mode = MeshDamping::Always;
    let mut m = GearModel::<Bearing3>::new(&sys, 0.95).unwrap();
    let opts = Options { transient: 50, periods: 20, energy: true, method: tight(), ..Options::default() };
    assert_work_balance(
        &simulate(&mut m, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &opts).unwrap(),
        MeshDamping::Always,
    );
}

fn assert_work_balance(out: &super::simulate::Output, mode: MeshDamping) {
    let e = out.energy.unwrap();
    assert!(out.event_counts[EventKind::ContactLoss as usize] > 0, "exercise impacts");
    assert!(out.disengagement_ratio() > 0.05, "exercise separated flight");
    let scale = e.work[3] + e.work[4] + e.work[5].abs();
    assert!((e.net_work() - e.energy_change).abs() < 1e-7 * scale, "{mode:?}: {e:?}");
}

/// Separated, the mesh force is 2ζ_m δ' with `MeshDamping::Always` (0 with `Contact`), and it
/// produces no friction (σ = 0) in any form: the accelerations are exactly those of the
/// damping force alone.
#[test]
fn damping_in_separation_acts_without_friction() {
    let mut sys = friction_system();
    let c = sys.params.mesh_damping;
    // inside the gap: δ = x + y1 − y2 − e = 0.33 (e(0) = 0.2, ė(0) = 0), δ' = 0.3 + 0.2 + 0.1
    let y3 = [0.01, -0.02, 0.5, 0.3, -0.2, 0.1];
    let y4 = [0.01, -0.02, 0.5, 0.0, 0.3, -0.2, 0.1, 0.0];
    let yt = [0.5, 0.1];
    for mode in MeshDamping::ALL {
        sys.params.mesh_damping_mode = mode;
        let f_expect = |dd: f64| if mode == MeshDamping::Always { c * dd } else { 0.0 };
        let p = sys.params.clone();
        let mut m3 = GearModel::<Bearing3>::new(&sys, 0.95).unwrap();
        m3.mode = Mode::Separated;
        let ct = m3.contact(0.0, &y3);
        assert_eq!((ct.sigma, ct.kappa, ct.gap), (0.0, 0.0, 0.0));
        let f = f_expect(ct.ddelta);
        assert!((ct.ddelta - 0.6).abs() < 1e-12 && ct.force == f, "{mode:?}: {ct:?}");
        let mut dy = [0.0; 6];
        m3.rhs(0.0, &y3, &mut dy);
        assert_eq!(dy[5], p.load - f);
        assert_eq!(
            dy[3],
            -p.bearing_damping[0] * y3[3] - p.bearing_stiffness[0] * y3[0] - p.mass_ratio[0] * f
        );
        let mut m4 = GearModel::<Bearing4>::new(&sys, 0.95).unwrap();
        m4.mode = Mode::Separated;
        let mut dy = [0.0; 8];
        m4.rhs(0.0, &y4, &mut dy);
        assert_eq!((dy[6], dy[7]), (p.rot_coef[0] * (p.load - f), p.rot_coef[1] * (f - p.load)));
        let mut mt = GearModel::<Torsional>::new(&sys, 0.95).unwrap();
        mt.mode = Mode::Separated;
        let ct = mt.contact(0.0, &yt);
        let mut dy = [0.0; 2];
        mt.rhs(0.0, &yt, &mut dy);
        assert_eq!(dy[1], p.load - f_expect(ct.ddelta));
        assert_eq!(Power::of::<2, Torsional>(&p, &yt, &ct).friction, 0.0);
    }
}

/// The 3-DOF and 4-DOF forms give the same δ(t).
#[test]
fn three_and_four_dof_forms_agree() {
    let mut p = params(0.1, 0.1, 0.15);
    p.mu = 0.1;
    p.arm_coef = [30.0, 12.0];
    let pairs = crate::mesh::equal_share_pairs(1.6, 0.87).unwrap();
    let fric = crate::mesh::FrictionGeometry::new(pairs, 0.0013, 0.0059, 0.0229).unwrap();
    let rect = RectangularStiffness::new(1.2, 0.8, 0.6).unwrap();
    let mesh = Mesh::new(Stiffness::Rectangular(rect), Some(fric)).unwrap();
    let opts = Options { periods: 30, samples_per_period: 16, method: tight(), ..Options::default() };
    let sys_m3 = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m3 = GearModel::<Bearing3>::new(&sys_m3, 0.95).unwrap();
    let sys_m4 = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m4 = GearModel::<Bearing4>::new(&sys_m4, 0.95).unwrap();
    let o3 = simulate(&mut m3, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &opts).unwrap();
    let o4 = simulate(&mut m4, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0], &opts).unwrap();
    assert!(o3.event_counts[0] > 0);
    for (a, b) in o3.sample_obs.chunks(7).zip(o4.sample_obs.chunks(7)) {
        assert!((a[0] - b[0]).abs() < 1e-8, "{} vs {}", a[0], b[0]);
    }
}

/// The 4-DOF form's rigid-body rotation drifts (with friction, quadratically: |s| ≈ 1.5e5 after
/// 3000 periods here, started as the bindings start it from a 3-DOF state) and does not act.
/// Neither the drift nor a common rotation of the start (1e6 on s1, s2, 100 on their rates) may
/// loosen δ's tolerance: δ(t) stays the 3-DOF one, and the work stays that of the 3-DOF run,
/// with no grazing re-integrations it does not make. (δ's tolerance scale, and the grazing band
/// it sets, were rtol·(|s1| + |s2| + …): 11 942 re-integrations and 2.4× the steps after 3000
/// periods, 240 and 5× the steps from the rotated start.)
#[test]
fn the_4dof_forms_drift_does_not_loosen_delta() {
    let sys = friction_system();
    let omega = 0.71; // P-1 with a contact loss and an impact every period
    let settle = Options { transient: 300, ..Options::default() };
    let o = simulate(
        &mut GearModel::<Bearing3>::new(&sys, omega).unwrap(),
        &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0],
        &settle,
    );
    let y3: [f64; 6] = o.unwrap().final_state.try_into().unwrap();
    let as_4dof = |c: f64, w: f64| [y3[0], y3[1], y3[2] + c, c, y3[3], y3[4], y3[5] + w, w];
    let run = |transient: u64, y4: [f64; 8]| {
        let opts = Options { transient, periods: 4, samples_per_period: 32, ..Options::default() };
        let o3 = simulate(&mut GearModel::<Bearing3>::new(&sys, omega).unwrap(), &y3, &opts).unwrap();
        let o4 = simulate(&mut GearModel::<Bearing4>::new(&sys, omega).unwrap(), &y4, &opts).unwrap();
        let d = o3.sample_obs.chunks(7).zip(o4.sample_obs.chunks(7)).map(|(a, b)| (a[0] - b[0]).abs());
        (d.fold(0.0, f64::max), o3, o4)
    };
    for (transient, c, w) in [(3000, 0.0, 0.0), (20, 1e6, 100.0)] {
        let (d, o3, o4) = run(transient, as_4dof(c, w));
        let (steps3, steps4) = (o3.stats.steps as f64, o4.stats.steps as f64);
        eprintln!(
            "{transient} periods from s += {c:e}, s' += {w}: |s1| = {:e}, max |δ4 − δ3| = {d:e}, steps {steps4} \
             (3dof {steps3}), grazings {} (3dof {})",
            o4.final_state[2].abs(),
            o4.grazings,
            o3.grazings
        );
        assert!(o4.final_state[2].abs() > 1e5, "the rotation must have drifted: {:?}", o4.final_state);
        assert!(o3.event_counts[0] > 0, "exercise contact losses");
        assert!(d < 1e-7, "{d:e}");
        assert_eq!(o4.grazings, o3.grazings);
        assert!(steps4 < 1.2 * steps3, "{steps4} steps, 3dof {steps3}");
    }
    // the tolerance magnitudes do not see a common rotation (but its round-off)
    let (m0, m1) = (Bearing4::magnitudes(&as_4dof(0.0, 0.0)), Bearing4::magnitudes(&as_4dof(1e6, 100.0)));
    assert!(m0.iter().zip(&m1).all(|(a, b)| (a - b).abs() < 1e-9), "{m0:?} {m1:?}");
}

#[test]
fn forced_failure_reports_time_and_state() {
    let p = params(0.1, 0.1, 0.15);
    let mesh = rect_mesh();
    let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m = GearModel::<Bearing3>::new(&sys_m, 0.95).unwrap();
    let opts = Options { periods: 100, max_steps_per_period: 50, method: tight(), ..Options::default() };
    match simulate(&mut m, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &opts) {
        Err(Error::Integration { kind, time, state, message }) => {
            assert_eq!(kind, crate::error::Failure::StepBudget, "{message}");
            assert!(message.contains("max_steps_per_period = 50"), "{message}");
            assert!(time > 0.0 && state.len() == 6, "{message}");
        }
        other => panic!("expected an integration error, got {other:?}"),
    }
}

#[test]
fn bad_input_refused() {
    let mut p = params(0.1, 0.1, 0.0);
    let mesh = rect_mesh();
    let sys = System::new(p.clone(), mesh.clone()).unwrap();
    assert!(GearModel::<Bearing3>::new(&sys, 0.0).is_err());
    assert!(GearModel::<Bearing3>::new(&sys, f64::NAN).is_err());
    p.mass_ratio[1] = -1.0;
    let e = System::new(p, mesh.clone()).unwrap_err().to_string();
    assert!(e.contains("mass_ratio[1]"), "{e}");
    let p = params(0.1, 0.1, 0.0);
    let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m = GearModel::<Bearing3>::new(&sys_m, 1.0).unwrap();
    let e = simulate(&mut m, &[f64::NAN; 6], &Options::default()).unwrap_err().to_string();
    assert!(e.contains("initial_state"), "{e}");
    let e = simulate(&mut m, &[0.0; 6], &Options { periods: 0, ..Options::default() }).unwrap_err();
    assert!(e.to_string().contains("periods"));
}

/// Throughput of the 3-DOF model (run with --ignored --nocapture).
#[test]
#[ignore]
fn bench_bearing3_throughput() {
    let mut p = params(0.1, 0.1, 0.2);
    p.mu = 0.1;
    p.arm_coef = [48.0, 3.0];
    let pairs = crate::mesh::equal_share_pairs(1.6456, 0.8737).unwrap();
    let fric = crate::mesh::FrictionGeometry::new(pairs, 0.0013, 0.0059, 0.0229).unwrap();
    let mesh =
        Mesh::new(Stiffness::Rectangular(RectangularStiffness::new(1.2, 0.8, 0.6456).unwrap()), Some(fric))
            .unwrap();
    let sys_m = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m = GearModel::<Bearing3>::new(&sys_m, 0.95).unwrap();
    let opts =
        Options { periods: 20000, method: Method::Dopri5 { rtol: 1e-8, atol: 1e-10 }, ..Options::default() };
    let t = std::time::Instant::now();
    let out = simulate(&mut m, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &opts).unwrap();
    let w = t.elapsed().as_secs_f64();
    eprintln!(
        "{:?} {:.1} ns/step {:.2} us/period",
        out.stats,
        w / out.stats.steps as f64 * 1e9,
        w / 20000.0 * 1e6
    );
}

/// Starting at rest exactly on the contact surface (δ = b) the state is classified as
/// separated, but the load pushes it into contact at once: the mode must switch at t0
/// (grazing), not stay separated with δ running away. Exact solution in contact:
/// δ − b = W (1 − cos τ), so b ≤ δ ≤ b + 2W forever.
#[test]
fn grazing_start_on_the_surface_enters_contact() {
    let w = 0.3;
    let p = params(w, 0.0, 0.0);
    let mesh = constant_mesh(1.0);
    let sys = System::new(p.clone(), mesh.clone()).unwrap();
    let mut m = GearModel::<Torsional>::new(&sys, 0.9).unwrap();
    let opts = Options { periods: 50, samples_per_period: 64, method: tight(), ..Options::default() };
    let out = simulate(&mut m, &[1.0, 0.0], &opts).unwrap();
    let max = out.sample_obs.chunks(super::simulate::N_OBS).map(|o| o[0]).fold(f64::MIN, f64::max);
    assert!(max <= 1.0 + 2.0 * w + 1e-9, "δ ran away: max {max}");
    assert!(max > 1.0 + 2.0 * w - 1e-3);
}

/// Parametric resonance of a rectangular TVMS without friction: with two-sided contact the
/// response outgrows the backlash and diverges; that is reported, with time and state.
#[test]
fn divergence_is_an_error_not_a_nan() {
    let mut p = params(0.354_001_189_859_291_24, 0.05, 0.0);
    p.te.clear();
    let rect = RectangularStiffness::new(1.3, 0.4534, 0.6456).unwrap();
    let sys = System::new(p, Mesh::new(Stiffness::Rectangular(rect), None).unwrap()).unwrap();
    let mut m = GearModel::<Torsional>::new(&sys, 1.7725).unwrap();
    let opts = Options { periods: 20_000, method: tight(), ..Options::default() };
    match simulate(&mut m, &[1.36, 0.01], &opts) {
        Err(Error::Integration { message, time, state, .. }) => {
            assert!(message.contains("diverged"), "{message}");
            assert!(time > 0.0 && state.iter().all(|v| v.is_finite()));
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

/// A bearing model with friction, transmission error and a rectangular TVMS (the paper's ε and
/// pitch point), for the tangent-flow tests.
fn friction_system() -> System {
    let mut p = params(0.1, 0.1, 0.2);
    p.mu = 0.1;
    p.arm_coef = [48.0, 3.0];
    let pairs = crate::mesh::equal_share_pairs(1.6456, 0.8737).unwrap();
    let fric = crate::mesh::FrictionGeometry::new(pairs, 0.0013, 0.0059, 0.0229).unwrap();
    let rect = RectangularStiffness::new(1.2, 0.8, 0.6456).unwrap();
    System::new(p, Mesh::new(Stiffness::Rectangular(rect), Some(fric)).unwrap()).unwrap()
}

/// The tangent flow is linear in the carried vectors: a run from [y, Q] gives M·Q, with M the
/// run from [y, I] — through impacts and saltations.
#[test]
fn tangent_flow_is_linear_in_the_initial_vectors() {
    use super::tangent::{with_identity, Tangent};
    let sys = friction_system();
    let y = [0.0, 0.0, 1.2, 0.0, 0.0, 0.0];
    let opts = Options { periods: 2, method: tight(), ..Options::default() };
    let mut m = GearModel::<Tangent<Bearing3>>::new(&sys, 0.95).unwrap();
    let z0: [f64; 42] = with_identity::<6, 42>(&y);
    let out = simulate(&mut m, &z0, &opts).unwrap();
    assert!(out.event_counts[0] > 0);
    let mono = &out.final_state[6..];
    // a non-trivial start: Q with columns mixing the unit vectors
    let mut z1 = z0;
    for j in 0..6 {
        for i in 0..6 {
            z1[6 + j * 6 + i] = ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.5;
        }
    }
    let out1 = simulate(&mut m, &z1, &opts).unwrap();
    for j in 0..6 {
        for i in 0..6 {
            let expect: f64 = (0..6).map(|k| mono[k * 6 + i] * z1[6 + j * 6 + k]).sum();
            let got = out1.final_state[6 + j * 6 + i];
            assert!((got - expect).abs() < 1e-8 * (1.0 + expect.abs()), "({i},{j}): {got} vs {expect}");
        }
    }
}

#[test]
fn spectrum_matches_manual_qr() {
    use super::tangent::{with_identity, Tangent};
    let sys = friction_system();
    let y0 = [0.0, 0.0, 1.2, 0.0, 0.0, 0.0];
    let opts = Options { method: tight(), ..Options::default() };
    let sp = crate::analysis::lyapunov::spectrum::<6, 42, Bearing3>(&sys, 0.95, &y0, 0, 0, 2, &opts).unwrap();
    // manual: two periods from identity each, QR by Gram–Schmidt of M2·Q1
    let mut m = GearModel::<Tangent<Bearing3>>::new(&sys, 0.95).unwrap();
    let one = |m: &mut GearModel<Tangent<Bearing3>>, y: &[f64; 6], n: u64| {
        let z: [f64; 42] = with_identity::<6, 42>(y);
        let o = Options { periods: 1, start_period: n, ..opts };
        simulate(m, &z, &o).unwrap().final_state
    };
    let gs = |a: &mut [[f64; 6]; 6]| -> [f64; 6] {
        let mut r = [0.0; 6];
        for j in 0..6 {
            for k in 0..j {
                let d: f64 = (0..6).map(|i| a[j][i] * a[k][i]).sum();
                for i in 0..6 {
                    a[j][i] -= d * a[k][i];
                }
            }
            let nrm = (0..6).map(|i| a[j][i] * a[j][i]).sum::<f64>().sqrt();
            for i in 0..6 {
                a[j][i] /= nrm;
            }
            r[j] = nrm.ln();
        }
        r
    };
    let f1 = one(&mut m, &y0, 0);
    let mut q = [[0.0; 6]; 6];
    for j in 0..6 {
        for i in 0..6 {
            q[j][i] = f1[6 + j * 6 + i];
        }
    }
    let r1 = gs(&mut q);
    let y1: [f64; 6] = f1[..6].try_into().unwrap();
    let f2 = one(&mut m, &y1, 1);
    let mut a = [[0.0; 6]; 6];
    for j in 0..6 {
        for i in 0..6 {
            a[j][i] = (0..6).map(|k| f2[6 + k * 6 + i] * q[j][k]).sum();
        }
    }
    let r2 = gs(&mut a);
    for j in 0..6 {
        let manual = 0.5 * (r1[j] + r2[j]);
        assert!((sp[j] - manual).abs() < 1e-8, "{j}: {} vs {manual}", sp[j]);
    }
}

/// A model reused for a second run starts from the right interval and mode (regression: the
/// initial mode was classified on the interval where the previous run ended, with its
/// transmission-error table extrapolated to u = 0).
#[test]
fn reused_model_gives_the_same_run() {
    let p = params(0.1, 0.1, 0.3);
    let rect = RectangularStiffness::new(1.2, 0.8, 0.6456).unwrap();
    let sys = System::new(p, Mesh::new(Stiffness::Rectangular(rect), None).unwrap()).unwrap();
    let opts = Options { periods: 3, method: tight(), ..Options::default() };
    let opts = Options { record_events: true, ..opts };
    // states on the drive side, in the gap and on the back side at u = 0 (e(0) = 0.3)
    for x in [1.301, 0.3, -0.701] {
        let y0 = [0.0, 0.0, x, 0.0, 0.0, 0.0];
        let mut fresh = GearModel::<Bearing3>::new(&sys, 0.95).unwrap();
        let a = simulate(&mut fresh, &y0, &opts).unwrap();
        let mut reused = GearModel::<Bearing3>::new(&sys, 0.95).unwrap();
        simulate(&mut reused, &[0.0, 0.0, 2.0, 0.0, 0.0, 0.0], &opts).unwrap();
        let b = simulate(&mut reused, &y0, &opts).unwrap();
        assert_eq!(a.final_state, b.final_state, "x = {x}");
        assert_eq!(a.event_time, b.event_time, "x = {x}");
    }
}

/// The tangent flow with saltation equals central differences of the period map, through
/// contact losses and impacts, with friction and the mesh damping in contact only (the vector
/// field jumps by 2ζ_m δ' and its friction at each event) and in every mode (by the friction of
/// 2ζ_m δ' alone).
#[test]
fn tangent_flow_matches_finite_differences_of_the_period_map() {
    use super::tangent::{with_identity, Tangent};
    for mode in MeshDamping::ALL {
        let mut sys = friction_system();
        sys.params.mesh_damping_mode = mode;
        let omega = 0.95;
        let opts = Options { method: tight(), ..Options::default() };
        let mut m = GearModel::<Bearing3>::new(&sys, omega).unwrap();
        let settle = Options { transient: 40, ..opts };
        let y: [f64; 6] = simulate(&mut m, &[0.0, 0.0, 1.2, 0.0, 0.0, 0.0], &settle).unwrap().final_state
            [..6]
            .try_into()
            .unwrap();
        let mut mt = GearModel::<Tangent<Bearing3>>::new(&sys, omega).unwrap();
        let out = simulate(&mut mt, &with_identity::<6, 42>(&y), &opts).unwrap();
        assert!(out.event_counts[EventKind::ContactLoss as usize] > 0, "{mode:?}: exercise impacts");
        let h = 1e-6;
        let mut map = |v: [f64; 6]| simulate(&mut m, &v, &opts).unwrap().final_state;
        for j in 0..6 {
            let (mut yp, mut ym) = (y, y);
            yp[j] += h;
            ym[j] -= h;
            let (fp, fm) = (map(yp), map(ym));
            for i in 0..6 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let tangent = out.final_state[6 + j * 6 + i];
                assert!(
                    (tangent - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{mode:?} ({i},{j}): {tangent} vs {fd}"
                );
            }
        }
    }
}
