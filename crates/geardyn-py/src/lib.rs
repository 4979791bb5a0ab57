//! Python bindings of geardyn-core: conversion, typed options and error mapping only, no
//! physics. The names and codes Python uses (event kinds, modes, observables, motion classes,
//! failure kinds, the Ω range) are exported from the core's own constants.

mod call;
mod convert;
mod errors;
mod model;
mod options;
mod sweep;

use geardyn_core::analysis::classify::MOTION_CODES;
use geardyn_core::analysis::settle::SETTLED_CODES;
use geardyn_core::error::FAILURE_NAMES;
use geardyn_core::mesh::PairStiffness;
use geardyn_core::model::simulate::{EventKind, Observables, Signal, BATCHES};
use geardyn_core::model::{MeshDamping, OMEGA_RANGE};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

/// Cancel every running core call (what Ctrl-C does; see geardyn_core::control).
#[pyfunction]
fn cancel_running() {
    geardyn_core::control::cancel_running()
}

/// Bytes the OS reports as available (None where unknown).
#[pyfunction]
fn available_memory() -> Option<u64> {
    geardyn_core::control::available_memory()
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
    // numpy's C API is imported on the first array made; make it here, at import, so that no
    // later conversion can meet a Ctrl-C inside that import (the numpy crate panics on it)
    let _ = PyArray1::<f64>::zeros(m.py(), 0, false);
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("GeardynError", m.py().get_type::<errors::GeardynError>())?;
    m.add("IntegrationError", m.py().get_type::<errors::IntegrationError>())?;
    m.add("EVENT_KINDS", EventKind::ALL.map(EventKind::name).to_vec())?;
    m.add("MODES", vec!["drive", "separated", "back"])?;
    m.add("METHODS", options::METHODS.to_vec())?;
    m.add("MESH_DAMPING_MODES", MeshDamping::ALL.map(MeshDamping::name).to_vec())?;
    m.add("OBSERVABLES", Observables::NAMES.to_vec())?;
    m.add("SIGNAL_COLUMNS", Signal::NAMES.to_vec())?;
    m.add("FAILURE_NAMES", FAILURE_NAMES.to_vec())?;
    m.add("MOTION_CODES", MOTION_CODES.to_vec())?;
    m.add("SETTLED_CODES", SETTLED_CODES.to_vec())?;
    // the fewest section points whose halves the settledness check compares
    m.add("SETTLE_MIN_POINTS", geardyn_core::analysis::settle::MIN_ROWS)?;
    m.add("MAX_PERIOD", geardyn_core::analysis::classify::MAX_PERIOD)?;
    m.add("BATCH_COLUMNS", convert::BATCH_COLUMNS.to_vec())?;
    m.add("BATCHES", BATCHES)?;
    m.add("OMEGA_RANGE", OMEGA_RANGE)?;
    m.add("SECTION_LEAD", geardyn_core::analysis::sweep::SECTION_LEAD)?;
    m.add("MAX_REVOLUTION", geardyn_core::mesh::MAX_REVOLUTION)?;
    m.add_class::<PyPairStiffness>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<options::Form>()?;
    m.add_class::<options::Solver>()?;
    m.add_class::<options::Run>()?;
    m.add_class::<options::Classify>()?;
    m.add_class::<options::Sweep>()?;
    m.add_function(wrap_pyfunction!(options::_from_kwargs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::speculative_points, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::assess, m)?)?;
    m.add_function(wrap_pyfunction!(cancel_running, m)?)?;
    m.add_function(wrap_pyfunction!(available_memory, m)?)?;
    Ok(())
}
