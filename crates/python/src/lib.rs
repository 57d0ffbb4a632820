//! The Python package `finopt` (PyO3 + rust-numpy): the library's calls with NumPy arrays in and
//! out. The API mirrors the Rust library, not the CLI: `load`/`loads` give a `Problem`, whose
//! methods simulate, evaluate and sweep; `optimize` and `export` are module functions. Gaits are
//! plain dicts in the gait JSON schema, so a result's `gait` goes back into `simulate`.
//!
//! Every long computation runs with the GIL released ([`Python::detach`]), so Python threads run
//! in parallel. Errors become `finopt.ProblemError` / `finopt.GaitError` (both `ValueError`s)
//! naming the key; no panic reaches Python.

use finopt_problems::gait::{Gait, GaitDocument};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    _finopt,
    ProblemError,
    PyValueError,
    "A problem file is malformed or non-physical; the message names the key."
);
create_exception!(
    _finopt,
    GaitError,
    PyValueError,
    "A gait dict does not match the gait schema or the problem; the message names the key."
);

/// A problem error as the Python exception.
fn problem_error(error: impl std::fmt::Display) -> PyErr {
    ProblemError::new_err(error.to_string())
}

/// A gait error as the Python exception.
fn gait_error(error: impl std::fmt::Display) -> PyErr {
    GaitError::new_err(error.to_string())
}

/// A validated problem: a fin, its limits, and optionally a default gait and an optimization.
#[pyclass(frozen, module = "finopt")]
struct Problem {
    inner: finopt_problems::Problem,
}

#[pymethods]
impl Problem {
    /// The problem's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The problem's description.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Number of rays N.
    #[getter]
    fn ray_count(&self) -> usize {
        self.inner.ray_count()
    }

    /// The names of the optimization variables, with units (empty without an `[optimize]`).
    #[getter]
    fn variable_names(&self) -> Vec<String> {
        self.inner.optimization.as_ref().map_or_else(Vec::new, |o| o.variable_names.clone())
    }

    /// The gait the problem implies when none is given (the `[optimize]` start, else `[gait]`),
    /// as a gait dict, or None.
    fn default_gait<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match self.inner.default_gait() {
            None => Ok(None),
            Some((gait, _)) => Ok(Some(to_python(py, &gait.to_document())?)),
        }
    }

    fn __repr__(&self) -> String {
        format!("Problem(name={:?}, ray_count={})", self.inner.name, self.inner.ray_count())
    }
}

/// Any serializable value as Python objects (dicts, lists, floats).
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A gait dict (or a result dict with a `gait` entry) as a validated gait.
fn gait_of(value: &Bound<'_, PyAny>) -> PyResult<Gait> {
    let value = match value.get_item("gait") {
        Ok(inner) if value.get_item("family").is_err() => inner,
        _ => value.clone(),
    };
    let document: GaitDocument = pythonize::depythonize(&value).map_err(|e| gait_error(format!("gait: {e}")))?;
    Gait::from_document(&document).map_err(gait_error)
}

/// Reads, parses and validates a problem file (TOML).
#[pyfunction]
fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Problem> {
    let inner = py.detach(|| finopt_problems::Problem::from_path(&path)).map_err(problem_error)?;
    Ok(Problem { inner })
}

/// Parses and validates problem text (TOML); `name` is used when the text has no `name` key.
#[pyfunction]
#[pyo3(signature = (text, name = "problem"))]
fn loads(text: &str, name: &str) -> PyResult<Problem> {
    let inner = finopt_problems::Problem::from_toml_str(text, "<string>", name).map_err(problem_error)?;
    Ok(Problem { inner })
}

/// Validates a gait dict and returns it in canonical form (every parameter present, numbers as
/// floats).
#[pyfunction]
fn gait<'py>(py: Python<'py>, value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &gait_of(value)?.to_document())
}

/// The Rust extension behind the `finopt` package.
#[pymodule]
fn _finopt(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ProblemError", m.py().get_type::<ProblemError>())?;
    m.add("GaitError", m.py().get_type::<GaitError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Problem>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(gait, m)?)?;
    Ok(())
}
