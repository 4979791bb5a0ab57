//! The gear-bearing model and its simulation, as seen from Python: dicts in, arrays out.

use crate::convert::{f64_of, item, opt_dict, pair_of, str_of, vec_of};
use crate::to_py;
use geardyn_core::analysis::classify::ClassifyOptions;
use geardyn_core::analysis::sweep::{sweep, Section, Starts, SweepOptions, SweepValue, SECTION_LEAD};
use geardyn_core::mesh::{
    Chebyshev, ConstantStiffness, FourierStiffness, FrictionGeometry, Mesh, PairPiece, PairStiffness,
    PiecewiseStiffness, RectangularStiffness, Stiffness,
};
use geardyn_core::model::simulate::{simulate, Method, Options, Output, N_OBS};
use geardyn_core::model::tangent::{with_identity, Tangent};
use geardyn_core::model::{Bearing3, Bearing4, Form, GearModel, Harmonic, Params, System, Torsional};
use geardyn_core::Error;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// pieces: list of (q_lo, q_hi, friction_sign, chebyshev coefficients) over [0, ε).
pub fn pairs_from(pieces: Vec<(f64, f64, f64, Vec<f64>)>, contact_ratio: f64) -> PyResult<PairStiffness> {
    let pieces = pieces
        .into_iter()
        .map(|(lo, hi, s, c)| Ok(PairPiece { stiffness: Chebyshev::new(lo, hi, c)?, friction_sign: s }))
        .collect::<geardyn_core::Result<Vec<_>>>()
        .map_err(to_py)?;
    PairStiffness::new(pieces, contact_ratio).map_err(to_py)
}

fn params_from(d: &Bound<'_, PyDict>) -> PyResult<Params> {
    let te = match d.get_item("te")? {
        None => Vec::new(),
        Some(v) => v
            .extract::<Vec<(f64, f64, f64)>>()
            .map_err(|_| to_py(Error::invalid("te", "must be a list of (order, amplitude, phase)")))?
            .into_iter()
            .map(|(order, amplitude, phase)| Harmonic { order, amplitude, phase })
            .collect(),
    };
    let p = Params {
        mass_ratio: pair_of(d, "mass_ratio")?,
        bearing_stiffness: pair_of(d, "bearing_stiffness")?,
        bearing_damping: pair_of(d, "bearing_damping")?,
        preload: pair_of(d, "preload")?,
        mesh_damping: f64_of(d, "mesh_damping")?,
        load: f64_of(d, "load")?,
        half_backlash: f64_of(d, "half_backlash")?,
        mu: f64_of(d, "mu")?,
        arm_coef: pair_of(d, "arm_coef")?,
        rot_coef: pair_of(d, "rot_coef")?,
        te,
    };
    p.validate().map_err(to_py)?;
    Ok(p)
}

fn mesh_from(d: &Bound<'_, PyDict>) -> PyResult<Mesh> {
    let pairs = match opt_dict(d, "pairs")? {
        None => None,
        Some(p) => {
            let pieces: Vec<(f64, f64, f64, Vec<f64>)> = item(&p, "pieces")?
                .extract()
                .map_err(|_| to_py(Error::invalid("pieces", "must be a list of (lo, hi, sign, coeffs)")))?;
            Some(pairs_from(pieces, f64_of(&p, "contact_ratio")?)?)
        }
    };
    let kind = str_of(d, "kind")?;
    let stiffness = match kind.as_str() {
        "piecewise" => {
            let pairs = pairs
                .clone()
                .ok_or_else(|| to_py(Error::invalid("pairs", "piecewise stiffness needs the pair pieces")))?;
            Stiffness::Piecewise(PiecewiseStiffness { pairs, scale: f64_of(d, "scale")? })
        }
        "fourier" => Stiffness::Fourier(
            FourierStiffness::new(
                f64_of(d, "a0")?,
                vec_of(d, "a")?,
                vec_of(d, "b")?,
                f64_of(d, "w_over_z1")?,
            )
            .map_err(to_py)?,
        ),
        "rectangular" => Stiffness::Rectangular(
            RectangularStiffness::new(
                f64_of(d, "double")?,
                f64_of(d, "single")?,
                f64_of(d, "double_fraction")?,
            )
            .map_err(to_py)?,
        ),
        "constant" => Stiffness::Constant(ConstantStiffness(f64_of(d, "value")?)),
        other => {
            return Err(to_py(Error::invalid(
                "kind",
                format!("must be piecewise, fourier, rectangular or constant, got {other:?}"),
            )))
        }
    };
    if let Stiffness::Piecewise(p) = &stiffness {
        geardyn_core::error::require_positive("scale", p.scale).map_err(to_py)?;
    }
    let friction = match (opt_dict(d, "friction")?, pairs) {
        (Some(f), Some(pairs)) => Some(
            FrictionGeometry::new(
                pairs,
                f64_of(&f, "rho_start")?,
                f64_of(&f, "base_pitch")?,
                f64_of(&f, "loa_length")?,
            )
            .map_err(to_py)?,
        ),
        (Some(_), None) => {
            return Err(to_py(Error::invalid("friction", "needs the pair pieces (load shares)")))
        }
        (None, _) => None,
    };
    Mesh::new(stiffness, friction).map_err(to_py)
}

fn options_from(d: &Bound<'_, PyDict>) -> PyResult<Options> {
    let get_u64 = |k: &str, default: u64| -> PyResult<u64> {
        match d.get_item(k)? {
            None => Ok(default),
            Some(v) => {
                v.extract::<u64>().map_err(|_| to_py(Error::invalid(k, "must be a non-negative integer")))
            }
        }
    };
    let get_bool = |k: &str| -> PyResult<bool> {
        Ok(d.get_item(k)?.map(|v| v.is_truthy()).transpose()?.unwrap_or(false))
    };
    let steps = get_u64("steps_per_period", 64)?;
    let steps = u32::try_from(steps).map_err(|_| to_py(Error::invalid("steps_per_period", "too large")))?;
    let method = match str_of(d, "method")?.as_str() {
        "dopri5" => Method::Dopri5 { rtol: f64_of(d, "rtol")?, atol: f64_of(d, "atol")? },
        "rk4" => Method::Rk4Blind { steps_per_period: steps },
        "rk4-events" => Method::Rk4Events { steps_per_period: steps },
        other => {
            return Err(to_py(Error::invalid(
                "method",
                format!("must be dopri5, rk4 or rk4-events, got {other:?}"),
            )))
        }
    };
    let spp = get_u64("samples_per_period", 0)?;
    let opts = Options {
        transient: get_u64("transient", 0)?,
        periods: get_u64("periods", 1)?,
        samples_per_period: u32::try_from(spp)
            .map_err(|_| to_py(Error::invalid("samples_per_period", "too large")))?,
        strobe_phase: d.get_item("strobe_phase")?.map(|v| v.extract::<f64>()).transpose()?.unwrap_or(0.0),
        method,
        record_events: get_bool("record_events")?,
        energy: get_bool("energy")?,
        max_steps: get_u64("max_steps", Options::default().max_steps)?,
        max_step_fraction: Options::default().max_step_fraction,
        start_period: get_u64("start_period", 0)?,
    };
    opts.validate().map_err(to_py)?;
    Ok(opts)
}

fn run_form<const N: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64],
    opts: &Options,
) -> geardyn_core::Result<Output>
where
    for<'a> GearModel<'a, F>: geardyn_core::ode::OdeSystem<N>,
{
    let y0: [f64; N] = y0.try_into().map_err(|_| {
        Error::invalid(
            "initial_state",
            format!("needs {N} values for the {} form, got {}", F::NAME, y0.len()),
        )
    })?;
    let mut model = GearModel::<F>::new(system, omega)?;
    simulate(&mut model, &y0, opts)
}

/// The model: dimensionless parameters, the mesh, and the state layout (form).
#[pyclass(name = "Model", module = "geardyn._core", frozen)]
pub struct PyModel {
    system: System,
    form: String,
}

fn sweep_form<const N: usize, const M: usize, F: Form<N>>(
    points: &[(&System, f64)],
    y0: &[f64],
    per_chain: &[Vec<f64>],
    opts: &SweepOptions,
) -> geardyn_core::Result<Vec<SweepValue>>
where
    Tangent<F>: Form<M>,
    for<'a> GearModel<'a, F>: geardyn_core::ode::OdeSystem<N>,
    for<'a> GearModel<'a, Tangent<F>>: geardyn_core::ode::OdeSystem<M>,
{
    let state = |v: &[f64]| -> geardyn_core::Result<[f64; N]> {
        v.try_into().map_err(|_| {
            Error::invalid(
                "initial_state",
                format!("needs {N} values for the {} form, got {}", F::NAME, v.len()),
            )
        })
    };
    let y0 = state(y0)?;
    if per_chain.is_empty() {
        sweep::<N, M, F>(points, Starts::All(&y0), opts)
    } else {
        let starts = per_chain.iter().map(|v| state(v)).collect::<geardyn_core::Result<Vec<_>>>()?;
        sweep::<N, M, F>(points, Starts::PerChain(&starts), opts)
    }
}

fn sweep_options_from(d: &Bound<'_, PyDict>) -> PyResult<SweepOptions> {
    let sim = options_from(d)?;
    let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> { d.get_item(k) };
    let usize_of = |k: &str, default: usize| -> PyResult<usize> {
        match get(k)? {
            None => Ok(default),
            Some(v) => {
                v.extract::<usize>().map_err(|_| to_py(Error::invalid(k, "must be a non-negative integer")))
            }
        }
    };
    let section = match d.get_item("section")?.map(|v| v.extract::<String>()).transpose()?.as_deref() {
        None | Some("stroboscopic") => Section::Stroboscopic,
        Some("contact_loss") => Section::ContactLoss,
        Some(other) => {
            return Err(to_py(Error::invalid(
                "section",
                format!("must be stroboscopic or contact_loss, got {other:?}"),
            )))
        }
    };
    let mut classify = ClassifyOptions::default();
    if let Some(v) = get("period_tol")? {
        classify.tol = v.extract()?;
    }
    if let Some(v) = get("lyapunov_threshold")? {
        classify.lyapunov_threshold = v.extract()?;
    }
    classify.max_period = usize_of("max_period", classify.max_period as usize)? as u32;
    let opts = SweepOptions {
        sim,
        section,
        continuation: d.get_item("continuation")?.map(|v| v.is_truthy()).transpose()?.unwrap_or(true),
        chain_length: usize_of("chain_length", 64)?,
        warmup: usize_of("warmup", 8)?,
        lyapunov_periods: usize_of("lyapunov_periods", 0)? as u64,
        classify,
        max_section_points: usize_of("max_section_points", 1000)?,
        threads: usize_of("threads", 1)?,
        chains: d.get_item("chains")?.map(|v| v.extract::<(usize, usize)>()).transpose()?,
    };
    opts.validate().map_err(to_py)?;
    Ok(opts)
}

fn sweep_dict<'py>(
    py: Python<'py>,
    values: Vec<SweepValue>,
    n_state: usize,
    wall: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let n = values.len();
    let width = SECTION_LEAD + n_state;
    let rows = values.iter().map(|v| v.section.len() / width).max().unwrap_or(0);
    let mut section = vec![f64::NAN; n * rows * width];
    let mut count = Vec::with_capacity(n);
    for (i, v) in values.iter().enumerate() {
        section[i * rows * width..i * rows * width + v.section.len()].copy_from_slice(&v.section);
        count.push((v.section.len() / width) as u64);
    }
    let col = |f: &dyn Fn(&SweepValue) -> f64| -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, values.iter().map(f).collect())
    };
    let d = PyDict::new(py);
    d.set_item("section", PyArray1::from_vec(py, section).reshape([n, rows, width])?)?;
    d.set_item("section_count", PyArray1::from_vec(py, count))?;
    d.set_item("disengagement_ratio", col(&|v| v.disengagement_ratio))?;
    d.set_item("back_side_ratio", col(&|v| v.back_side_ratio))?;
    d.set_item("impacts_per_period", col(&|v| v.impacts_per_period))?;
    d.set_item("line_fraction", col(&|v| v.line_fraction))?;
    d.set_item("lyapunov", col(&|v| v.lyapunov))?;
    d.set_item("motion_code", PyArray1::from_vec(py, values.iter().map(|v| v.motion.code()).collect()))?;
    let counts: Vec<u64> = values.iter().flat_map(|v| v.event_counts).collect();
    d.set_item("event_counts", PyArray1::from_vec(py, counts).reshape([n, 4])?)?;
    d.set_item("steps", PyArray1::from_vec(py, values.iter().map(|v| v.stats.steps).collect()))?;
    d.set_item("rejected", PyArray1::from_vec(py, values.iter().map(|v| v.stats.rejected).collect()))?;
    d.set_item("rhs_evals", PyArray1::from_vec(py, values.iter().map(|v| v.stats.rhs_evals).collect()))?;
    let finals: Vec<f64> = values.iter().flat_map(|v| v.final_state.iter().copied()).collect();
    d.set_item("final_state", PyArray1::from_vec(py, finals).reshape([n, n_state])?)?;
    d.set_item("error", values.iter().map(|v| v.error.clone()).collect::<Vec<_>>())?;
    d.set_item("wall_time_s", wall)?;
    Ok(d)
}

/// Sweep over (model, Ω) points: models[i] at omegas[i], in parallel chains (see the core docs).
#[pyfunction]
pub fn sweep_points<'py>(
    py: Python<'py>,
    models: Vec<Py<PyModel>>,
    omegas: Vec<f64>,
    initial_state: Vec<f64>,
    options: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    if models.len() != omegas.len() || models.is_empty() {
        return Err(to_py(Error::invalid(
            "omegas",
            format!("need one Ω per model and at least one point, got {} and {}", models.len(), omegas.len()),
        )));
    }
    let form = models[0].get().form.clone();
    if models.iter().any(|m| m.get().form != form) {
        return Err(to_py(Error::invalid("models", "all points of a sweep must use the same form")));
    }
    let opts = sweep_options_from(options)?;
    let per_chain: Vec<Vec<f64>> =
        options.get_item("initial_states")?.map(|v| v.extract()).transpose()?.unwrap_or_default();
    let n_state = models[0].get().state_len();
    let t0 = std::time::Instant::now();
    let values = py
        .detach(|| {
            let points: Vec<(&System, f64)> =
                models.iter().map(|m| &m.get().system).zip(omegas.iter().copied()).collect();
            match form.as_str() {
                "torsional" => sweep_form::<2, 6, Torsional>(&points, &initial_state, &per_chain, &opts),
                "bearing3" => sweep_form::<6, 42, Bearing3>(&points, &initial_state, &per_chain, &opts),
                _ => sweep_form::<8, 72, Bearing4>(&points, &initial_state, &per_chain, &opts),
            }
        })
        .map_err(to_py)?;
    sweep_dict(py, values, n_state, t0.elapsed().as_secs_f64())
}

/// Classify a section sequence (rows × columns), optionally with a Lyapunov exponent.
#[pyfunction]
#[pyo3(signature = (points, columns, lyapunov=None, tol=1e-5, max_period=64))]
pub fn classify_section(
    points: Vec<f64>,
    columns: usize,
    lyapunov: Option<f64>,
    tol: f64,
    max_period: u32,
) -> (i32, f64) {
    let opts = ClassifyOptions { tol, max_period, ..ClassifyOptions::default() };
    let (m, lf) = geardyn_core::analysis::classify::classify(&points, columns, lyapunov, &opts);
    (m.code(), lf)
}

/// A tangent run: the state is [y, Φ] with Φ(0) = I; returns the output of the augmented form.
fn run_tangent<const N: usize, const M: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64],
    phi0: Option<&[f64]>,
    opts: &Options,
) -> geardyn_core::Result<Output>
where
    Tangent<F>: Form<M>,
    for<'a> GearModel<'a, Tangent<F>>: geardyn_core::ode::OdeSystem<M>,
{
    let y: [f64; N] = y0.try_into().map_err(|_| {
        Error::invalid(
            "initial_state",
            format!("needs {N} values for the {} form, got {}", F::NAME, y0.len()),
        )
    })?;
    let mut z: [f64; M] = with_identity::<N, M>(&y);
    if let Some(phi) = phi0 {
        if phi.len() != N * N {
            return Err(Error::invalid(
                "tangent_initial",
                format!("needs {} values (N×N, column-major)", N * N),
            ));
        }
        z[N..].copy_from_slice(phi);
    }
    let mut model = GearModel::<Tangent<F>>::new(system, omega)?;
    simulate(&mut model, &z, opts)
}

fn lyapunov_form<const N: usize, const M: usize, F: Form<N>>(
    system: &System,
    omega: f64,
    y0: &[f64],
    burn_in: u64,
    periods: u64,
    opts: &Options,
) -> geardyn_core::Result<(Vec<f64>, f64)>
where
    Tangent<F>: Form<M>,
    for<'a> GearModel<'a, F>: geardyn_core::ode::OdeSystem<N>,
    for<'a> GearModel<'a, Tangent<F>>: geardyn_core::ode::OdeSystem<M>,
{
    use geardyn_core::analysis::lyapunov::{largest_two_trajectory, spectrum};
    let y: [f64; N] = y0.try_into().map_err(|_| {
        Error::invalid(
            "initial_state",
            format!("needs {N} values for the {} form, got {}", F::NAME, y0.len()),
        )
    })?;
    let sp = spectrum::<N, M, F>(system, omega, &y, opts.start_period, burn_in, periods, opts)?;
    let two =
        largest_two_trajectory::<N, F>(system, omega, &y, opts.start_period, burn_in + periods, 1e-7, opts)?;
    Ok((sp, two))
}

impl PyModel {
    pub fn run_tangent(
        &self,
        omega: f64,
        y0: &[f64],
        phi0: Option<&[f64]>,
        opts: &Options,
    ) -> geardyn_core::Result<Output> {
        match self.form.as_str() {
            "torsional" => run_tangent::<2, 6, Torsional>(&self.system, omega, y0, phi0, opts),
            "bearing3" => run_tangent::<6, 42, Bearing3>(&self.system, omega, y0, phi0, opts),
            _ => run_tangent::<8, 72, Bearing4>(&self.system, omega, y0, phi0, opts),
        }
    }

    pub fn run(&self, omega: f64, y0: &[f64], opts: &Options) -> geardyn_core::Result<Output> {
        match self.form.as_str() {
            "torsional" => run_form::<2, Torsional>(&self.system, omega, y0, opts),
            "bearing3" => run_form::<6, Bearing3>(&self.system, omega, y0, opts),
            _ => run_form::<8, Bearing4>(&self.system, omega, y0, opts),
        }
    }

    pub fn state_len(&self) -> usize {
        match self.form.as_str() {
            "torsional" => 2,
            "bearing3" => 6,
            _ => 8,
        }
    }
}

fn array2<'py>(py: Python<'py>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = v.len().checked_div(cols).unwrap_or(0);
    Ok(PyArray1::from_vec(py, v).reshape([rows, cols])?.into_any())
}

#[pymethods]
impl PyModel {
    #[new]
    fn new(params: &Bound<'_, PyDict>, mesh: &Bound<'_, PyDict>, form: &str) -> PyResult<Self> {
        if !matches!(form, "torsional" | "bearing3" | "bearing4") {
            return Err(to_py(Error::invalid(
                "form",
                format!("must be torsional, bearing3 or bearing4, got {form:?}"),
            )));
        }
        let system = System::new(params_from(params)?, mesh_from(mesh)?).map_err(to_py)?;
        Ok(Self { system, form: form.to_string() })
    }

    #[getter]
    fn n_state(&self) -> usize {
        self.state_len()
    }

    /// Lyapunov spectrum (per mesh period) by the tangent flow with saltation, and the
    /// two-trajectory estimate of the largest exponent (a cross-check).
    fn lyapunov(
        &self,
        py: Python<'_>,
        omega: f64,
        initial_state: Vec<f64>,
        burn_in: u64,
        periods: u64,
        options: &Bound<'_, PyDict>,
    ) -> PyResult<(Vec<f64>, f64)> {
        let opts = options_from(options)?;
        if periods == 0 {
            return Err(to_py(Error::invalid("periods", "must be ≥ 1")));
        }
        py.detach(|| match self.form.as_str() {
            "torsional" => {
                lyapunov_form::<2, 6, Torsional>(&self.system, omega, &initial_state, burn_in, periods, &opts)
            }
            "bearing3" => {
                lyapunov_form::<6, 42, Bearing3>(&self.system, omega, &initial_state, burn_in, periods, &opts)
            }
            _ => {
                lyapunov_form::<8, 72, Bearing4>(&self.system, omega, &initial_state, burn_in, periods, &opts)
            }
        })
        .map_err(to_py)
    }

    /// Mesh-period breakpoints (phases) the integrator lands on.
    fn breakpoints(&self) -> Vec<f64> {
        self.system.mesh.breakpoints().to_vec()
    }

    /// Integrate from `initial_state`; returns a dict of arrays (see geardyn.simulate).
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        omega: f64,
        initial_state: Vec<f64>,
        options: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = options_from(options)?;
        let tangent = options.get_item("tangent")?.map(|v| v.is_truthy()).transpose()?.unwrap_or(false);
        let phi0: Option<Vec<f64>> = options.get_item("tangent_initial")?.map(|v| v.extract()).transpose()?;
        let t0 = std::time::Instant::now();
        let out = py
            .detach(|| {
                if tangent {
                    self.run_tangent(omega, &initial_state, phi0.as_deref(), &opts)
                } else {
                    self.run(omega, &initial_state, &opts)
                }
            })
            .map_err(to_py)?;
        let wall = t0.elapsed().as_secs_f64();
        output_dict(py, out, wall)
    }
}

pub fn output_dict<'py>(py: Python<'py>, out: Output, wall: f64) -> PyResult<Bound<'py, PyDict>> {
    let n = out.n_state;
    let d = PyDict::new(py);
    d.set_item("sample_time", PyArray1::from_vec(py, out.sample_time))?;
    d.set_item("sample_state", array2(py, out.sample_state, n)?)?;
    d.set_item("sample_obs", array2(py, out.sample_obs, N_OBS)?)?;
    d.set_item("strobe_time", PyArray1::from_vec(py, out.strobe_time))?;
    d.set_item("strobe_state", array2(py, out.strobe_state, n)?)?;
    d.set_item("strobe_obs", array2(py, out.strobe_obs, N_OBS)?)?;
    d.set_item("event_time", PyArray1::from_vec(py, out.event_time))?;
    d.set_item("event_kind", PyArray1::from_vec(py, out.event_kind))?;
    d.set_item("event_state", array2(py, out.event_state, n)?)?;
    d.set_item("event_obs", array2(py, out.event_obs, N_OBS)?)?;
    d.set_item("mode_time", out.mode_time.to_vec())?;
    d.set_item("recorded_time", out.recorded_time)?;
    d.set_item("event_counts", out.event_counts.to_vec())?;
    let s = out.stats;
    let stats = PyDict::new(py);
    stats.set_item("steps", s.steps)?;
    stats.set_item("rejected", s.rejected)?;
    stats.set_item("rhs_evals", s.rhs_evals)?;
    stats.set_item("restarts", s.restarts)?;
    stats.set_item("wall_time_s", wall)?;
    d.set_item("stats", stats)?;
    d.set_item("final_state", out.final_state)?;
    d.set_item("final_mode", out.final_mode.map(|m| m.index()))?;
    d.set_item("min_loss_speed", out.min_loss_speed)?;
    if let Some(e) = out.energy {
        let ed = PyDict::new(py);
        for (name, v) in ["load", "te", "parametric", "bearing", "mesh", "friction"].iter().zip(e.work) {
            ed.set_item(*name, v)?;
        }
        ed.set_item("energy_change", e.energy_change)?;
        d.set_item("energy", ed)?;
    } else {
        d.set_item("energy", py.None())?;
    }
    Ok(d)
}
