//! Python bindings of geardyn-core: conversion and error mapping only, no physics.

mod convert;
mod model;

use geardyn_core::mesh::PairStiffness;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(_core, GeardynError, PyValueError, "An error raised by the geardyn core.");
create_exception!(_core, IntegrationError, GeardynError, "The integrator could not continue.");

/// Every core error crosses the boundary as a Python exception carrying its message.
pub(crate) fn to_py(err: geardyn_core::Error) -> PyErr {
    match err {
        geardyn_core::Error::Integration { .. } => IntegrationError::new_err(err.to_string()),
        _ => GeardynError::new_err(err.to_string()),
    }
}

/// The exact piecewise pair stiffness handed to the core (see geardyn.stiffness.mesh).
#[pyclass(name = "PairStiffness", module = "geardyn._core", frozen)]
struct PyPairStiffness {
    inner: PairStiffness,
}

#[pymethods]
impl PyPairStiffness {
    /// pieces: list of (q_lo, q_hi, friction_sign, chebyshev_coefficients); q in base pitches.
    #[new]
    fn new(pieces: Vec<(f64, f64, f64, Vec<f64>)>, contact_ratio: f64) -> PyResult<Self> {
        Ok(Self { inner: model::pairs_from(pieces, contact_ratio)? })
    }

    /// Mesh stiffness at mesh phases u (each reduced to [0, 1)).
    fn mesh<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = u.as_slice()?;
        let k: Vec<f64> = py.detach(|| u.iter().map(|&x| self.inner.mesh(x - x.floor())).collect());
        Ok(PyArray1::from_vec(py, k))
    }

    /// Pair stiffness at pair coordinates q (NaN outside [0, ε)).
    fn pair<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = q.as_slice()?;
        let k: Vec<f64> = q.iter().map(|&x| self.inner.pair(x).map_or(f64::NAN, |p| p.0)).collect();
        Ok(PyArray1::from_vec(py, k))
    }

    /// Exact mean over one mesh period.
    #[getter]
    fn mean(&self) -> f64 {
        self.inner.mean()
    }

    /// Breakpoints in one mesh period: list of (phase, kind, pair).
    fn breakpoints(&self) -> Vec<(f64, &'static str, usize)> {
        self.inner.breakpoints().iter().map(|b| (b.phase, b.kind.name(), b.pair)).collect()
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("GeardynError", m.py().get_type::<GeardynError>())?;
    m.add("IntegrationError", m.py().get_type::<IntegrationError>())?;
    m.add_class::<PyPairStiffness>()?;
    m.add_class::<model::PyModel>()?;
    m.add_function(wrap_pyfunction!(model::sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(model::classify_section, m)?)?;
    Ok(())
}
