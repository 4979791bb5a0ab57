//! The gear-bearing model and its simulation, as seen from Python: dicts in, arrays out.

use crate::convert::{f64_of, item, opt_dict, pair_of, str_of, vec_of};
use crate::to_py;
use geardyn_core::mesh::{
    Chebyshev, ConstantStiffness, FourierStiffness, FrictionGeometry, Mesh, PairPiece, PairStiffness,
    PiecewiseStiffness, RectangularStiffness, Stiffness,
};
use geardyn_core::model::simulate::{simulate, Method, Options, Output, N_OBS};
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

impl PyModel {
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
        let t0 = std::time::Instant::now();
        let out = py.detach(|| self.run(omega, &initial_state, &opts)).map_err(to_py)?;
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
