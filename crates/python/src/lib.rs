//! The Python package `finopt` (PyO3 + rust-numpy): the library's calls with NumPy arrays in and
//! out. The API mirrors the Rust library, not the CLI: `load`/`loads` give a `Problem`, whose
//! methods simulate, evaluate and sweep; `optimize` and `export` are module functions. Gaits are
//! plain dicts in the gait JSON schema, so a result's `gait` goes back into `simulate`.
//!
//! Every long computation runs with the GIL released ([`Python::detach`]), so Python threads run
//! in parallel. Errors become `finopt.ProblemError` / `finopt.GaitError` (both `ValueError`s)
//! naming the key; no panic reaches Python.

use finopt_numerics::Choice;
use finopt_problems::gait::{Gait, GaitDocument};
use finopt_problems::optimization::LimitMode;
use finopt_rig::evaluation::evaluate_gait_until;
use finopt_rig::export::{Column, ExportSettings, ServoSettings, Units, export_gait_until};
use finopt_rig::gait_choice::{GaitRequest, resolve_gait};
use finopt_rig::simulation::{Sampling, Workspace, csv_header, csv_row, simulate_clamped, simulate_clamped_until};
use finopt_rig::sweep::{SweepPlan, SweepSettings};
use finopt_solvers::optimize::{OptimizeSettings, optimize as optimize_problem};
use finopt_solvers::{HistoryEntry, Observer, SolverKind};
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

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

/// A message for Python, its numbers in short form (`1e308`, not 309 digits), as the CLI's.
fn message(error: impl std::fmt::Display) -> String {
    finopt_problems::error::compact_numbers(&error.to_string())
}

/// A problem error as the Python exception.
fn problem_error(error: impl std::fmt::Display) -> PyErr {
    ProblemError::new_err(message(error))
}

/// A gait error as the Python exception.
fn gait_error(error: impl std::fmt::Display) -> PyErr {
    GaitError::new_err(message(error))
}

/// Any other bad value as a `ValueError`.
fn value_error(error: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message(error))
}

/// A validated problem: a fin, its limits, and optionally a default gait and an optimization.
#[pyclass(frozen, module = "finopt")]
struct Problem {
    inner: finopt_problems::Problem,
    /// The fin, built once (its quadrature rules are sized at construction).
    fin: finopt_model::Fin,
    /// The problem file's bytes (what a result's `provenance.problem_sha256` is checked against).
    source: Vec<u8>,
    /// Where it was read from: the path, or `<string>` for `loads`.
    origin: String,
}

impl Problem {
    /// Wraps a validated problem read from `origin`, building its fin once.
    fn new(inner: finopt_problems::Problem, source: Vec<u8>, origin: String) -> PyResult<Self> {
        let fin = inner.build_fin().map_err(problem_error)?;
        Ok(Self { inner, fin, source, origin })
    }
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

    /// What the problem describes, as `finopt check` prints it: the fin, the limits, the
    /// optimization's variables and constraint rows, and the start point's objective and worst
    /// margins (one string, a line each).
    fn report(&self, py: Python<'_>) -> String {
        py.detach(|| finopt_problems::report::problem_report(&self.inner, &self.origin).join("\n"))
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

    /// Inverse dynamics of one gait with the surge joint clamped, over `periods` periods of
    /// `samples_per_period` samples (`t_j = j/(M f)`).
    ///
    /// The gait is, in this order: `gait` (a gait dict, or a result dict with a `gait`), the
    /// traveling sine of `amplitude_deg`, `frequency_hz`, `phase_deg` (the problem's `[gait]`
    /// filling the ones not given), the problem's `[optimize]` start, its `[gait]`. Returns a
    /// dict of NumPy arrays keyed exactly by the CSV columns of `finopt simulate` (`t_s`,
    /// `q1_rad`, …, `qd1_rad_s`, …, `Fx_N`, `Fy_N`, `Fz_N`, `tau1_Nm`, …, `tau1_hydro_Nm`, …,
    /// `tau1_membrane_Nm`, …, `tau1_rigid_Nm`, …).
    #[pyo3(signature = (gait = None, *, amplitude_deg = None, frequency_hz = None, phase_deg = None, samples_per_period = 100, periods = 1))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        gait: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = amplitude_arg)] amplitude_deg: Option<f64>,
        #[pyo3(from_py_with = frequency_arg)] frequency_hz: Option<f64>,
        #[pyo3(from_py_with = phase_arg)] phase_deg: Option<f64>,
        #[pyo3(from_py_with = samples_arg)] samples_per_period: usize,
        #[pyo3(from_py_with = periods_arg)] periods: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let file = gait.map(|g| gait_of(g).map(|gait| (std::path::PathBuf::from("<gait>"), gait))).transpose()?;
        let request = GaitRequest { file, amplitude_deg, frequency_hz, phase_deg };
        let (gait, _) = resolve_gait(&self.inner, request).map_err(gait_error)?;
        let sampling = Sampling::checked(periods, samples_per_period).map_err(problem_error)?;
        let fin = &self.fin;
        let n = fin.ray_count();
        let header = csv_header(n);
        let (columns, non_finite) = interruptible(py, |stop| {
            let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(sampling.sample_count()); header.len()];
            let mut row = Vec::with_capacity(header.len());
            let mut non_finite = None;
            simulate_clamped_until(fin, &gait, sampling, &mut Workspace::new(n), stop, |sample| {
                csv_row(&sample, &mut row);
                if non_finite.is_none() {
                    non_finite = finopt_rig::simulation::non_finite_value(&header, &row);
                }
                for (column, value) in columns.iter_mut().zip(&row) {
                    column.push(*value);
                }
            });
            (columns, non_finite)
        })?;
        if let Some(reason) = non_finite {
            return Err(gait_error(format!("gait: {reason}")));
        }
        columns_dict(py, header.iter().map(String::as_str), columns)
    }

    /// Mean thrust and peak forces and torques of every traveling sine of the grid amplitude ×
    /// frequency × spacing × phase (degrees, Hz, m), each over one period at
    /// `samples_per_period` samples, in parallel. An axis left None takes the problem's value.
    /// Returns a dict of NumPy arrays keyed by the CSV columns of `finopt sweep`, one entry per
    /// gait (amplitude, then frequency, then spacing, then phase varying fastest).
    #[pyo3(signature = (phase_deg, amplitude_deg = None, frequency_hz = None, spacing_m = None, samples_per_period = 64))]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = phases_arg)] phase_deg: Vec<f64>,
        #[pyo3(from_py_with = amplitudes_arg)] amplitude_deg: Option<Vec<f64>>,
        #[pyo3(from_py_with = frequencies_arg)] frequency_hz: Option<Vec<f64>>,
        #[pyo3(from_py_with = spacings_arg)] spacing_m: Option<Vec<f64>>,
        #[pyo3(from_py_with = samples_arg)] samples_per_period: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let settings = SweepSettings {
            amplitudes_deg: amplitude_deg,
            frequencies_hz: frequency_hz,
            spacings_m: spacing_m,
            phases_deg: phase_deg,
            samples_per_period,
        };
        let plan = SweepPlan::new(&self.inner, &settings).map_err(problem_error)?;
        let Some(sweep) = interruptible(py, |stop| plan.run_until(&|| {}, stop))? else {
            return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"));
        };
        let header = sweep.csv_header();
        let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(sweep.rows.len()); header.len()];
        for row in &sweep.rows {
            let values = sweep.csv_row(row);
            if let Some(reason) = finopt_rig::simulation::non_finite_value(&header, &values) {
                return Err(gait_error(format!("sweep: {reason}")));
            }
            for (column, value) in columns.iter_mut().zip(values) {
                column.push(value);
            }
        }
        columns_dict(py, header.iter().map(String::as_str), columns)
    }

    /// The objective, means, peaks and every constraint kind's worst row (limits at every
    /// instant, true Coulomb sign) of `gait` at `samples_per_period` (default: the problem's M):
    /// the document of `finopt evaluate --json`.
    #[pyo3(signature = (gait, samples_per_period = None))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        gait: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = optional_samples_arg)] samples_per_period: Option<usize>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let gait = gait_of(gait)?;
        if gait.ray_count() != self.inner.ray_count() {
            return Err(gait_error(format!(
                "ray_count: the gait has {} rays, the fin of problem {} has {}",
                gait.ray_count(),
                self.inner.name,
                self.inner.ray_count()
            )));
        }
        // The library bounds samples_per_period (≥ 1, a memory estimate) before allocating.
        // Ctrl-C stops the evaluation within a sample or a limited series.
        let result = interruptible(py, |stop| evaluate_gait_until(&self.inner, &gait, samples_per_period, stop))?
            .map_err(problem_error)?
            .ok_or_else(|| pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"))?;
        to_python(py, &result.record(&self.inner.name))
    }

    /// For the benchmark: mean seconds of the library work of [`Problem::simulate`] (the
    /// default gait, no Python objects), over `repeats` runs.
    #[pyo3(signature = (samples_per_period = 64, periods = 1, repeats = 1000))]
    fn _library_simulate_seconds(
        &self,
        py: Python<'_>,
        samples_per_period: usize,
        periods: usize,
        repeats: usize,
    ) -> PyResult<f64> {
        let (gait, _) = resolve_gait(&self.inner, GaitRequest::default()).map_err(gait_error)?;
        let sampling = Sampling::checked(periods, samples_per_period).map_err(problem_error)?;
        let fin = &self.fin;
        let n = fin.ray_count();
        let width = csv_header(n).len();
        let started = std::time::Instant::now();
        py.detach(|| {
            for _ in 0..repeats.max(1) {
                let mut columns: Vec<Vec<f64>> = vec![Vec::with_capacity(sampling.sample_count()); width];
                let mut row = Vec::with_capacity(width);
                simulate_clamped(fin, &gait, sampling, &mut Workspace::new(n), |sample| {
                    csv_row(&sample, &mut row);
                    for (column, value) in columns.iter_mut().zip(&row) {
                        column.push(*value);
                    }
                });
                std::hint::black_box(columns);
            }
        });
        Ok(started.elapsed().as_secs_f64() / repeats.max(1) as f64)
    }

    fn __repr__(&self) -> String {
        format!("Problem(name={:?}, ray_count={})", self.inner.name, self.inner.ray_count())
    }
}

/// A dict of NumPy arrays, one per named column (each array takes its column without a copy).
fn columns_dict<'py, 'k>(
    py: Python<'py>,
    names: impl IntoIterator<Item = &'k str>,
    columns: Vec<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, column) in names.into_iter().zip(columns) {
        dict.set_item(name, column.into_pyarray(py))?;
    }
    Ok(dict)
}

/// Any serializable value as Python objects (dicts, lists, floats).
fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value).map_err(value_error)
}

/// Runs `work` with the GIL released and Ctrl-C watched: SIGINT sets the flag `work` gets (a
/// handler chained before Python's own, which still runs), so a long loop stops at its next
/// step; then the interrupt is raised as `KeyboardInterrupt`.
fn interruptible<R: Send>(py: Python<'_>, work: impl FnOnce(&finopt_solvers::StopFlag) -> R + Send) -> PyResult<R> {
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let id = signal_hook::flag::register(signal_hook::consts::SIGINT, interrupted.clone()).ok();
    let result = py.detach(|| work(&interrupted));
    if let Some(id) = id {
        signal_hook::low_level::unregister(id);
    }
    if interrupted.load(std::sync::atomic::Ordering::Relaxed) {
        py.check_signals()?;
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"));
    }
    Ok(result)
}

/// The one conversion of a Python integer argument: a non-negative integer (a Python or NumPy
/// int) of at most `max`, else `ValueError` naming `name` (PyO3's own extraction would raise
/// OverflowError for -1 or 2**64 and TypeError for 64.0).
fn count_of(value: &Bound<'_, PyAny>, name: &str, max: u64) -> PyResult<u64> {
    use pyo3::types::PyBool;
    let invalid = |reason: String| Err(PyValueError::new_err(format!("{name}: {reason}")));
    if value.is_instance_of::<PyBool>() || value.hasattr("__index__").ok() != Some(true) {
        let kind = value.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        return invalid(format!(
            "must be an integer (got {kind} {})",
            finopt_problems::error::shorten(&value.to_string())
        ));
    }
    let Ok(number) = value.call_method0("__index__").and_then(|i| i.extract::<i128>()) else {
        return invalid(format!("must be at most {max} (got a larger integer)"));
    };
    if number < 0 {
        return invalid(format!("must be ≥ 0 (got {number})"));
    }
    if number > i128::from(max) {
        return invalid(format!(
            "must be at most {max} (got {})",
            finopt_problems::error::compact_number(number as f64)
        ));
    }
    Ok(number as u64)
}

/// The one conversion of a Python list-of-numbers argument: a number (one value), a list or
/// tuple of numbers, or a NumPy array (through `tolist`); `ValueError` naming `name` otherwise.
fn floats_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let json = json_of(value, name, 0)?;
    let number = |v: &serde_json::Value, at: String| {
        v.as_f64().ok_or_else(|| PyValueError::new_err(format!("{at}: must be a number (got {v})")))
    };
    match &json {
        serde_json::Value::Array(items) => {
            items.iter().enumerate().map(|(k, v)| number(v, format!("{name}[{k}]"))).collect()
        }
        other => Ok(vec![number(other, name.to_string())?]),
    }
}

/// Pairs of numbers (`[(a, b), ...]`, or an N × 2 NumPy array), `ValueError` naming `name`.
fn pairs_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<(f64, f64)>> {
    let json = json_of(value, name, 0)?;
    let serde_json::Value::Array(items) = &json else {
        return Err(PyValueError::new_err(format!("{name}: must be a list of pairs (got {json})")));
    };
    items
        .iter()
        .enumerate()
        .map(|(k, item)| match item.as_array().map(Vec::as_slice) {
            Some([a, b]) if a.is_number() && b.is_number() => {
                Ok((a.as_f64().unwrap_or(f64::NAN), b.as_f64().unwrap_or(f64::NAN)))
            }
            _ => Err(PyValueError::new_err(format!("{name}[{k}]: must be a pair of numbers (got {item})"))),
        })
        .collect()
}

/// A count of at most `u32::MAX`.
fn count(value: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    count_of(value, name, u64::from(u32::MAX)).map(|v| v as usize)
}

/// A seed: any `u64`.
fn seed_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    count_of(value, name, u64::MAX)
}

/// A count of at most `u32::MAX`, as `u32`.
fn count32(value: &Bound<'_, PyAny>, name: &str) -> PyResult<u32> {
    count_of(value, name, u64::from(u32::MAX)).map(|v| v as u32)
}

/// An optional count (`None` stays `None`).
fn optional_count(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<usize>> {
    if value.is_none() { Ok(None) } else { count(value, name).map(Some) }
}

/// An optional list of numbers.
fn optional_floats(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<f64>>> {
    if value.is_none() { Ok(None) } else { floats_of(value, name).map(Some) }
}

/// An optional `(from, to)` range.
fn optional_range(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<(f64, f64)>> {
    if value.is_none() {
        return Ok(None);
    }
    match floats_of(value, name)?.as_slice() {
        [from, to] => Ok(Some((*from, *to))),
        other => Err(PyValueError::new_err(format!("{name}: must be two numbers (from, to) (got {})", other.len()))),
    }
}

/// Optional pairs of numbers (`None` stays `None`).
fn optional_pairs(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<(f64, f64)>>> {
    if value.is_none() { Ok(None) } else { pairs_of(value, name).map(Some) }
}

/// The one conversion of a Python number argument: a finite int or float (Python or NumPy),
/// else `ValueError` naming `name` (PyO3's own extraction raises TypeError for `"30"`).
fn number_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    match json_of(value, name, 0)? {
        serde_json::Value::Number(number) => number
            .as_f64()
            .filter(|v| v.is_finite())
            .ok_or_else(|| PyValueError::new_err(format!("{name}: must be a finite number"))),
        other => Err(PyValueError::new_err(format!(
            "{name}: must be a number (got {})",
            finopt_problems::error::shorten(&other.to_string())
        ))),
    }
}

/// The one conversion of a Python flag argument: `True`/`False` (or a NumPy bool), else
/// `ValueError` naming `name` (1, "yes" and None are not flags).
fn flag_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    match json_of(value, name, 0)? {
        serde_json::Value::Bool(flag) => Ok(flag),
        other => Err(PyValueError::new_err(format!(
            "{name}: must be True or False (got {})",
            finopt_problems::error::shorten(&other.to_string())
        ))),
    }
}

/// `int 5`, `list [1, 2]`: a wrong value's type and (shortened) text, for a message.
fn described(value: &Bound<'_, PyAny>) -> String {
    let kind = value.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    let text = value.str().map(|s| s.to_string()).unwrap_or_default();
    format!("{kind} {}", finopt_problems::error::shorten(&text))
}

/// The one conversion of a Python string argument: a `str` (or a subclass, `np.str_`), else
/// `ValueError` naming `name` (PyO3's own extraction raises TypeError for 5).
fn text_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    match value.cast::<pyo3::types::PyString>() {
        Ok(text) => Ok(text.to_cow()?.into_owned()),
        Err(_) => Err(PyValueError::new_err(format!("{name}: must be a string (got {})", described(value)))),
    }
}

/// A string argument naming one of a [`Choice`]'s values (the library's one spelling), else
/// `ValueError` naming `name` and listing them.
fn choice_of<T: Choice>(value: &Bound<'_, PyAny>, name: &str) -> PyResult<T> {
    let Ok(text) = value.cast::<pyo3::types::PyString>() else {
        return Err(PyValueError::new_err(format!(
            "{name}: must be a string, one of {} (got {})",
            T::names(),
            described(value)
        )));
    };
    T::from_name(&text.to_cow()?).map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

/// A list (or tuple) of strings, one string a list of one; a wrong type's message lists
/// `choices`, the strings themselves are the library's to check (it names what is wrong).
fn choices_of(value: &Bound<'_, PyAny>, name: &str, choices: &[&str]) -> PyResult<Vec<String>> {
    use pyo3::types::{PyList, PyString, PyTuple};
    let listed = choices.join(", ");
    let text = |item: &Bound<'_, PyAny>, at: String| match item.cast::<PyString>() {
        Ok(text) => Ok(text.to_cow()?.into_owned()),
        Err(_) => {
            Err(PyValueError::new_err(format!("{at}: must be a string, one of {listed} (got {})", described(item))))
        }
    };
    if value.cast::<PyString>().is_ok() {
        return Ok(vec![text(value, name.to_string())?]);
    }
    let items: Vec<Bound<'_, PyAny>> = if let Ok(list) = value.cast::<PyList>() {
        list.iter().collect()
    } else if let Ok(tuple) = value.cast::<PyTuple>() {
        tuple.iter().collect()
    } else {
        return Err(PyValueError::new_err(format!(
            "{name}: must be a list of strings, each one of {listed} (got {})",
            described(value)
        )));
    };
    items.iter().enumerate().map(|(k, item)| text(item, format!("{name}[{k}]"))).collect()
}

/// The one conversion of a Python path argument: a `str` or an `os.PathLike` (`pathlib.Path`),
/// else `ValueError` naming `name`.
fn path_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<std::path::PathBuf> {
    let fspath = value.py().import("os")?.getattr("fspath")?;
    match fspath.call1((value,)).and_then(|path| path.cast_into::<pyo3::types::PyString>().map_err(PyErr::from)) {
        Ok(path) => Ok(std::path::PathBuf::from(path.to_cow()?.as_ref())),
        Err(_) => Err(PyValueError::new_err(format!(
            "{name}: must be a path, a str or os.PathLike (got {})",
            described(value)
        ))),
    }
}

/// A list (or tuple) of paths; one path is a list of one.
fn paths_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<std::path::PathBuf>> {
    use pyo3::types::{PyList, PyTuple};
    let items: Vec<Bound<'_, PyAny>> = if let Ok(list) = value.cast::<PyList>() {
        list.iter().collect()
    } else if let Ok(tuple) = value.cast::<PyTuple>() {
        tuple.iter().collect()
    } else {
        return path_of(value, name).map(|path| vec![path]).map_err(|_| {
            PyValueError::new_err(format!(
                "{name}: must be a list of paths (str or os.PathLike) (got {})",
                described(value)
            ))
        });
    };
    items.iter().enumerate().map(|(k, item)| path_of(item, &format!("{name}[{k}]"))).collect()
}

/// A lag: `"auto"` or seconds, as a string or a number (the text `Lag::parse` reads).
fn lag_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    if value.cast::<pyo3::types::PyString>().is_ok() {
        return text_of(value, name);
    }
    let number = value.cast::<pyo3::types::PyBool>().is_err().then(|| number_of(value, name).ok()).flatten();
    match number {
        Some(seconds) => Ok(format!("{seconds}")),
        None => Err(PyValueError::new_err(format!(
            "{name}: must be \"auto\" or a number of seconds (got {})",
            described(value)
        ))),
    }
}

/// An optional number (`None` stays `None`).
fn optional_number(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<f64>> {
    if value.is_none() { Ok(None) } else { number_of(value, name).map(Some) }
}

/// The `from_py_with` converter of each argument: `name: "python name" => converter -> type`,
/// the converter one of the conversions above (each error names the argument).
/// A converter may be generic (`choice_of::<SolverKind>`) and take more arguments after the name
/// (`choices_of(&CHOICES)`: the choices).
macro_rules! converters {
    ($($function:ident: $name:literal => $convert:ident $(::<$generic:ty>)? $(($($extra:expr),*))? -> $type:ty;)*) => {$(
        #[doc = concat!("The `", $name, "` argument ([`", stringify!($convert), "`]).")]
        fn $function(value: &Bound<'_, PyAny>) -> PyResult<$type> {
            $convert $(::<$generic>)? (value, $name $($(, $extra)*)?)
        }
    )*};
}

converters! {
    seed_arg: "seed" => seed_of -> u64;
    samples_arg: "samples_per_period" => count -> usize;
    optional_samples_arg: "samples_per_period" => optional_count -> Option<usize>;
    periods_arg: "periods" => count -> usize;
    export_periods_arg: "periods" => count32 -> u32;
    points_arg: "points" => count -> usize;
    order_arg: "order" => count -> usize;
    starts_arg: "starts" => optional_count -> Option<usize>;
    max_evaluations_arg: "max_evaluations" => optional_count -> Option<usize>;
    phases_arg: "phase_deg" => floats_of -> Vec<f64>;
    amplitudes_arg: "amplitude_deg" => optional_floats -> Option<Vec<f64>>;
    frequencies_arg: "frequency_hz" => optional_floats -> Option<Vec<f64>>;
    spacings_arg: "spacing_m" => optional_floats -> Option<Vec<f64>>;
    thrust_range_arg: "thrust_n" => optional_range -> Option<(f64, f64)>;
    fraction_range_arg: "thrust_fraction" => optional_range -> Option<(f64, f64)>;
    schedule_arg: "schedule" => optional_pairs -> Option<Vec<(f64, f64)>>;
    rate_arg: "rate_hz" => number_of -> f64;
    ramp_arg: "ramp_s" => number_of -> f64;
    transition_arg: "transition_s" => number_of -> f64;
    max_transition_arg: "max_transition_s" => number_of -> f64;
    cutoff_arg: "cutoff_hz" => number_of -> f64;
    amplitude_arg: "amplitude_deg" => optional_number -> Option<f64>;
    frequency_arg: "frequency_hz" => optional_number -> Option<f64>;
    phase_arg: "phase_deg" => optional_number -> Option<f64>;
    torque_constant_arg: "torque_constant_nm_per_a" => optional_number -> Option<f64>;
    force_arg: "force" => flag_of -> bool;
    contained_start_arg: "contained_start" => flag_of -> bool;
    text_arg: "text" => text_of -> String;
    name_arg: "name" => text_of -> String;
    solver_arg: "solver" => choice_of::<SolverKind> -> SolverKind;
    limits_arg: "limits" => choice_of::<LimitMode> -> LimitMode;
    minimize_arg: "minimize" => choice_of::<finopt_solvers::map::MapCost> -> finopt_solvers::map::MapCost;
    units_arg: "units" => choice_of::<finopt_rig::table::UnitsName> -> finopt_rig::table::UnitsName;
    fit_arg: "fit" => choices_of(&finopt_model::Coefficient::ALL.map(finopt_model::Coefficient::key)) -> Vec<String>;
    lag_arg: "lag" => lag_of -> String;
    path_arg: "path" => path_of -> std::path::PathBuf;
    data_arg: "data" => paths_of -> Vec<std::path::PathBuf>;
}

/// Deepest nesting of dicts, lists and tuples accepted from Python (a gait document has 3).
const MAX_NESTING: usize = 32;

/// The one conversion of a Python value into a JSON document: dicts (string keys), lists,
/// tuples, strings, bools, ints, finite floats, None, and NumPy scalars and arrays (through
/// `.item()` / `.tolist()`). Nested at most [`MAX_NESTING`] deep (checked before descending, so
/// the recursion is bounded); anything else, NaN and infinities are refused naming the path.
fn json_of(value: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};
    use serde_json::Value;
    if depth > MAX_NESTING {
        let (outer, nested) = path.split_once('[').map_or((path, ""), |(outer, _)| (outer, "[…]"));
        return Err(gait_error(format!("{outer}{nested}: nested deeper than {MAX_NESTING} levels")));
    }
    if value.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if value.cast::<PyInt>().is_ok() {
        return match (value.extract::<i64>(), value.extract::<u64>()) {
            (Ok(i), _) => Ok(Value::from(i)),
            (_, Ok(u)) => Ok(Value::from(u)),
            _ => Err(gait_error(format!("{path}: the integer is too large"))),
        };
    }
    if let Ok(f) = value.cast::<PyFloat>() {
        let v = f.value();
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| gait_error(format!("{path}: must be a finite number (got {v})")));
    }
    if value.cast::<PyString>().is_ok() {
        return Ok(Value::String(value.extract::<String>()?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (key, item) in dict.iter() {
            let key: String = key.extract().map_err(|_| gait_error(format!("{path}: keys must be strings")))?;
            let inner = json_of(&item, &format!("{path}.{key}"), depth + 1)?;
            map.insert(key, inner);
        }
        return Ok(Value::Object(map));
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(list) = value.cast::<PyList>() {
        Some(list.iter().collect())
    } else if let Ok(tuple) = value.cast::<PyTuple>() {
        Some(tuple.iter().collect())
    } else {
        None
    };
    if let Some(items) = items {
        let values = items.iter().enumerate().map(|(k, item)| json_of(item, &format!("{path}[{k}]"), depth + 1));
        return values.collect::<PyResult<Vec<_>>>().map(Value::Array);
    }
    // NumPy scalars (np.float32, np.int64, np.bool_, ...) and arrays, by their own conversions.
    let numpy = value.get_type().module().is_ok_and(|m| m.extract::<String>().is_ok_and(|m| m == "numpy"));
    if numpy {
        let ndim: usize = value.getattr("ndim").and_then(|d| d.extract()).unwrap_or(0);
        let plain = if ndim == 0 { value.call_method0("item")? } else { value.call_method0("tolist")? };
        return json_of(&plain, path, depth + 1);
    }
    let type_name = value.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string());
    Err(gait_error(format!("{path}: unsupported type {type_name}")))
}

/// A gait dict (or a result dict with a `gait` entry) as a validated gait.
fn gait_of(value: &Bound<'_, PyAny>) -> PyResult<Gait> {
    let value = match value.get_item("gait") {
        Ok(inner) if value.get_item("family").is_err() => inner,
        _ => value.clone(),
    };
    let document: GaitDocument =
        serde_json::from_value(json_of(&value, "gait", 0)?).map_err(|e| gait_error(format!("gait: {e}")))?;
    Gait::from_document(&document).map_err(gait_error)
}

/// Reads, parses and validates a problem file (TOML).
#[pyfunction]
fn load(py: Python<'_>, #[pyo3(from_py_with = path_arg)] path: std::path::PathBuf) -> PyResult<Problem> {
    let (inner, source) = py
        .detach(|| {
            let text = finopt_problems::error::read_text(&path)?;
            let inner = finopt_problems::Problem::from_toml_str(
                &text,
                &path.display().to_string(),
                &path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "problem".into()),
            )?;
            Ok::<_, finopt_problems::error::ProblemError>((inner, text.into_bytes()))
        })
        .map_err(problem_error)?;
    Problem::new(inner, source, path.display().to_string())
}

/// Parses and validates problem text (TOML); `name` is used when the text has no `name` key.
#[pyfunction]
#[pyo3(signature = (text, name = "problem".to_string()))]
fn loads(
    #[pyo3(from_py_with = text_arg)] text: String,
    #[pyo3(from_py_with = name_arg)] name: String,
) -> PyResult<Problem> {
    let inner = finopt_problems::Problem::from_toml_str(&text, "<string>", &name).map_err(problem_error)?;
    Problem::new(inner, text.as_bytes().to_vec(), "<string>".to_string())
}

/// Validates a gait dict and returns it in canonical form (every parameter present, numbers as
/// floats).
#[pyfunction]
fn gait<'py>(py: Python<'py>, value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, &gait_of(value)?.to_document())
}

/// The progress of a Python solve: the callback (called with the GIL held) with every
/// iteration of every start, a stop when it returns a false value (`False`, `np.False_`) or
/// raises, and Ctrl-C: SIGINT sets `interrupted` (a flag the signal handler sets, chained before
/// Python's own), which every start, on any thread, sees at its next iteration.
struct ProgressCallback {
    callback: Option<Py<PyAny>>,
    stop: std::sync::atomic::AtomicBool,
    error: std::sync::Mutex<Option<PyErr>>,
    interrupted: finopt_solvers::StopFlag,
}

impl ProgressCallback {
    /// No callback: only Ctrl-C (`interrupted`) stops the solve.
    fn stop_only(interrupted: &finopt_solvers::StopFlag) -> Self {
        Self {
            callback: None,
            stop: std::sync::atomic::AtomicBool::new(false),
            error: std::sync::Mutex::new(None),
            interrupted: interrupted.clone(),
        }
    }

    fn record(&self, start: Option<usize>, entry: &HistoryEntry) {
        use std::sync::atomic::Ordering::Relaxed;
        if self.stop.load(Relaxed) || self.interrupted.load(Relaxed) {
            return;
        }
        let Some(callback) = &self.callback else { return };
        Python::attach(|py| {
            let fail = |error: PyErr| {
                self.stop.store(true, Relaxed);
                let mut slot = self.error.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                slot.get_or_insert(error);
            };
            if let Err(error) = py.check_signals() {
                return fail(error);
            }
            let record = to_python(py, entry).and_then(|record| {
                if let Some(start) = start {
                    record.set_item("start", start)?;
                }
                callback.call1(py, (record,))
            });
            // None goes on; a value whose truth cannot be told (an array, a raising __bool__)
            // is the callback's error, raised when the solve returns.
            match record.and_then(|value| {
                let value = value.bind(py);
                if value.is_none() { Ok(true) } else { value.is_truthy() }
            }) {
                Ok(true) => {}
                Ok(false) => self.stop.store(true, Relaxed),
                Err(error) => fail(error),
            }
        });
    }

    fn stopping(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        self.stop.load(Relaxed) || self.interrupted.load(Relaxed)
    }
}

impl Observer for ProgressCallback {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        self.record(None, entry);
    }

    fn stop_requested(&self) -> bool {
        self.stopping()
    }

    fn starts_observer(&self) -> Option<&dyn finopt_solvers::StartsObserver> {
        Some(self)
    }

    fn stop_flag(&self) -> Option<finopt_solvers::StopFlag> {
        Some(self.interrupted.clone())
    }
}

impl finopt_solvers::StartsObserver for ProgressCallback {
    fn on_iteration(&self, start: usize, entry: &HistoryEntry) {
        self.record(Some(start), entry);
    }

    fn stop_requested(&self) -> bool {
        self.stopping()
    }

    fn stop_flag(&self) -> Option<finopt_solvers::StopFlag> {
        Some(self.interrupted.clone())
    }
}

/// Maximizes the problem's objective over its `[optimize]` variables within its limits and
/// verifies the optimum; returns the document `finopt optimize` writes to RESULT.json, its
/// `history` as a dict of NumPy arrays (`iteration`, `objective`, `violation`, `step`,
/// `evaluations`).
///
/// `solver`: `sqp` (default), `lbfgs-al`, `nelder-mead`, `pso` or `grid`. `starts`: number of
/// starts (default: 8 for sqp and lbfgs-al on problems of up to 12 variables, else 1). `seed`:
/// every random choice. `start`: a gait dict (or result dict) of the problem's family to start
/// from. `limits`: `continuous` (default: every limit holds at every instant of the motion) or
/// `sampled` (only at the M samples, for comparison). `progress`: called with each iteration's
/// record (a dict; with several starts it holds the start's index as `start`, the starts
/// running in parallel); returning a false value (`False`, `np.False_`) stops the solve (status
/// `stopped`). Ctrl-C raises `KeyboardInterrupt` within an iteration, with or without `progress`.
#[pyfunction]
#[pyo3(signature = (problem, *, solver = SolverKind::Sqp, starts = None, seed = 0, start = None, limits = LimitMode::Continuous, max_evaluations = None, progress = None, contained_start = true))]
#[allow(clippy::too_many_arguments)]
fn optimize<'py>(
    py: Python<'py>,
    problem: &Problem,
    #[pyo3(from_py_with = solver_arg)] solver: SolverKind,
    #[pyo3(from_py_with = starts_arg)] starts: Option<usize>,
    #[pyo3(from_py_with = seed_arg)] seed: u64,
    start: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = limits_arg)] limits: LimitMode,
    #[pyo3(from_py_with = max_evaluations_arg)] max_evaluations: Option<usize>,
    progress: Option<Py<PyAny>>,
    #[pyo3(from_py_with = contained_start_arg)] contained_start: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let Some(optimization) = problem.inner.optimization.as_ref() else {
        return Err(problem_error(format!("{}: the problem has no [optimize] section", problem.inner.name)));
    };
    let start = match start {
        None => None,
        Some(value) => {
            let gait = gait_of(value)?;
            Some(optimization.variables_of(&gait).map_err(|reason| gait_error(format!("start: {reason}")))?)
        }
    };
    let settings = OptimizeSettings::builder()
        .solver(solver)
        .starts(starts)
        .seed(seed)
        .max_evaluations(max_evaluations)
        .start(start)
        .limit_mode(limits)
        .contained_start(contained_start)
        .build()
        .map_err(value_error)?;
    // Ctrl-C stops every start at its next iteration (the flag of `interruptible`).
    let (result, error) = interruptible(py, |interrupted| {
        let mut observer = ProgressCallback {
            callback: progress,
            stop: std::sync::atomic::AtomicBool::new(false),
            error: std::sync::Mutex::new(None),
            interrupted: interrupted.clone(),
        };
        let result = optimize_problem(optimization, &settings, &mut observer);
        (result, observer.error.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner()))
    })?;
    // A callback that raised re-raises here.
    if let Some(error) = error {
        return Err(error);
    }
    let result = result.map_err(value_error)?;
    // Like every output, the result records where it came from (so `export` can refuse it for
    // another problem file).
    let provenance = finopt_problems::provenance::Provenance::new(
        None,
        Some(&problem.source),
        vec!["python".into(), "finopt.optimize".into()],
    );
    let stamped = finopt_problems::provenance::stamp(&result, &provenance).map_err(value_error)?;
    let document = to_python(py, &stamped)?;
    let history = &result.history;
    let series: [(&str, Vec<f64>); 3] = [
        ("objective", history.iter().map(|h| h.objective).collect()),
        ("violation", history.iter().map(|h| h.violation).collect()),
        ("step", history.iter().map(|h| h.step).collect()),
    ];
    let arrays = PyDict::new(py);
    let counts: Vec<i64> = history.iter().map(|h| h.iteration as i64).collect();
    arrays.set_item("iteration", counts.into_pyarray(py))?;
    for (name, values) in series {
        arrays.set_item(name, values.into_pyarray(py))?;
    }
    let counts: Vec<i64> = history.iter().map(|h| h.evaluations as i64).collect();
    arrays.set_item("evaluations", counts.into_pyarray(py))?;
    document.set_item("history", arrays)?;
    Ok(document)
}

/// The least-power gait for every demanded mean thrust, forward and reverse, within the limits
/// at every instant; returns the document `finopt map` writes to MAP.json (`forward`, `reverse`,
/// `points` in increasing demand, each with `demand_N`, `gait`, `mean_thrust_N`,
/// `mean_positive_power_W`, `peak_torque_Nm`, `worst_margin`, `status`, `feasible`;
/// `branch_switches`; `statistics`; `provenance`).
///
/// `points`: number of demands, evenly spaced, ends included (2 to 1001). `thrust_n`: a
/// `(from, to)` range in newtons inside what the fin can push; `thrust_fraction`: a range as
/// fractions of the largest reverse (−1) and forward (1) thrust; neither: the whole range.
/// `minimize`: `mean-power` (the mean positive power P̄⁺) or `peak-torque`.
/// `solver`, `starts`, `seed`, `max_evaluations`: as `optimize` (`starts` for the two ends; the
/// points start from their neighbours). Ctrl-C raises `KeyboardInterrupt` within an iteration.
#[pyfunction(name = "map")]
#[pyo3(signature = (problem, *, points = 21, thrust_n = None, thrust_fraction = None, minimize = finopt_solvers::map::MapCost::MeanPositivePower, solver = SolverKind::Sqp, starts = None, seed = 0, max_evaluations = None))]
#[allow(clippy::too_many_arguments)]
fn thrust_map<'py>(
    py: Python<'py>,
    problem: &Problem,
    #[pyo3(from_py_with = points_arg)] points: usize,
    #[pyo3(from_py_with = thrust_range_arg)] thrust_n: Option<(f64, f64)>,
    #[pyo3(from_py_with = fraction_range_arg)] thrust_fraction: Option<(f64, f64)>,
    #[pyo3(from_py_with = minimize_arg)] minimize: finopt_solvers::map::MapCost,
    #[pyo3(from_py_with = solver_arg)] solver: SolverKind,
    #[pyo3(from_py_with = starts_arg)] starts: Option<usize>,
    #[pyo3(from_py_with = seed_arg)] seed: u64,
    #[pyo3(from_py_with = max_evaluations_arg)] max_evaluations: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    use finopt_solvers::map::{MapRange, MapSettings};
    let Some(optimization) = problem.inner.optimization.as_ref() else {
        return Err(problem_error(format!("{}: the problem has no [optimize] section", problem.inner.name)));
    };
    let range = match (thrust_n, thrust_fraction) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("thrust_n and thrust_fraction: give one of them")),
        (Some((from, to)), None) => MapRange::ThrustN(from, to),
        (None, Some((from, to))) => MapRange::Fraction(from, to),
        (None, None) => MapRange::Full,
    };
    let settings = OptimizeSettings::builder()
        .solver(solver)
        .starts(starts)
        .seed(seed)
        .max_evaluations(max_evaluations)
        .build()
        .and_then(|optimize| MapSettings::new(points, range, optimize))
        .map(|settings| settings.with_cost(minimize))
        .map_err(value_error)?;
    let result = interruptible(py, |interrupted| {
        let mut observer = ProgressCallback::stop_only(interrupted);
        finopt_solvers::map::map(optimization, &settings, &mut observer, &|_, _| {})
    })?;
    let result = result.map_err(value_error)?;
    let provenance = finopt_problems::provenance::Provenance::new(
        None,
        Some(&problem.source),
        vec!["python".into(), "finopt.map".into()],
    );
    let stamped = finopt_problems::provenance::stamp(&result, &provenance).map_err(value_error)?;
    to_python(py, &stamped)
}

/// A servo joint table of `result_or_gait` for the rig of `problem`: the amplitude ramps in over
/// `ramp_s` (a C² quintic), plays `periods` steady periods and ramps out, sampled at `rate_hz`;
/// every instant of that motion (ramps included, and the servo commands after rounding to
/// counts with `units="servo"`) is checked against the problem's limits, and a violation
/// raises `ValueError` naming the ray, the time and the excess. Returns a dict of NumPy arrays
/// keyed by the CSV columns of `finopt export` (`t_s`, `q1_rad`… or `q1_deg`…/`q1_counts`…,
/// rates, `tau1_Nm`…, `Fz_N`). `units`: `rad`, `deg` or `servo` (Herkulex DRS-0201: 1024
/// counts over 320°, centre 512). A rate below 10 rows per gait period is refused unless
/// `force` (it would alias the motion), and so is a result whose `provenance` records another
/// problem file (its SHA-256) or a hash that cannot be read.
///
/// With `schedule` (a list of `(t_s, thrust_N)` rows, as `finopt export --schedule` reads them),
/// `result_or_gait` is a map (`finopt.map`'s document) and the table follows the demand: each
/// demand's gait from the map, the changes blended C² over `transition_s` (lengthened up to
/// `max_transition_s` until the limits hold); the dict then also has `demand_N`,
/// `mean_thrust_N` and `transitions` (each change's `kind`, `start_s`, `duration_s`, `from_N`,
/// `to_N`, `lengthened`, `settle_s`). Ctrl-C raises `KeyboardInterrupt` within a few thousand
/// rows (or an iteration of a demand's gait solve).
#[pyfunction]
#[pyo3(signature = (result_or_gait, problem, *, rate_hz = 100.0, periods = 10, ramp_s = 2.5, units = finopt_rig::table::UnitsName::Rad, force = false, schedule = None, transition_s = 0.5, max_transition_s = 10.0))]
#[allow(clippy::too_many_arguments)] // Python keyword arguments, one per export setting
fn export<'py>(
    py: Python<'py>,
    result_or_gait: &Bound<'py, PyAny>,
    problem: &Problem,
    #[pyo3(from_py_with = rate_arg)] rate_hz: f64,
    #[pyo3(from_py_with = export_periods_arg)] periods: u32,
    #[pyo3(from_py_with = ramp_arg)] ramp_s: f64,
    #[pyo3(from_py_with = units_arg)] units: finopt_rig::table::UnitsName,
    #[pyo3(from_py_with = force_arg)] force: bool,
    #[pyo3(from_py_with = schedule_arg)] schedule: Option<Vec<(f64, f64)>>,
    #[pyo3(from_py_with = transition_arg)] transition_s: f64,
    #[pyo3(from_py_with = max_transition_arg)] max_transition_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if let Some(schedule) = schedule {
        let settings = finopt_rig::schedule::ScheduleSettings { rate_hz, ramp_s, transition_s, max_transition_s };
        return export_schedule(py, result_or_gait, problem, &schedule, settings, units, force);
    }
    let gait = gait_of(result_or_gait)?;
    // A result computed for another problem file (by its recorded SHA-256) is refused, as by the CLI.
    // Only what the check reads: a result dict also holds NumPy arrays (its history).
    let mut document = serde_json::Map::new();
    for key in ["provenance", "problem"] {
        if let Ok(value) = result_or_gait.get_item(key) {
            let value = json_of(&value, &format!("result_or_gait.{key}"), 0)?;
            document.insert(key.to_string(), value);
        }
    }
    let document = serde_json::Value::Object(document);
    finopt_rig::export::ProblemMatch::check(&document, &problem.source, "the result", force)
        .map_err(|e| PyValueError::new_err(e.to_string().replace("force the export", "force=True the export")))?;
    let units = export_units(units, problem.inner.ray_count());
    let settings = ExportSettings { rate_hz, periods, ramp_s, allow_coarse_rate: force };
    // Ctrl-C stops the export within a few thousand rows and raises KeyboardInterrupt.
    let export = interruptible(py, |stop| export_gait_until(&problem.inner, &gait, settings, &units, stop))?
        .map_err(value_error)?;
    let dict = PyDict::new(py);
    for (name, column) in export.columns {
        match column {
            Column::Real(values) => dict.set_item(name, values.into_pyarray(py))?,
            Column::Counts(values) => dict.set_item(name, values.into_pyarray(py))?,
        }
    }
    Ok(dict)
}

/// The units of an export, for a fin of `n` rays (servo counts of the DRS-0201).
fn export_units(units: finopt_rig::table::UnitsName, n: usize) -> Units {
    units.units(|| ServoSettings::drs_0201(n))
}

/// `export` with a schedule: a map's gaits played to follow the demand rows.
fn export_schedule<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    problem: &Problem,
    schedule: &[(f64, f64)],
    settings: finopt_rig::schedule::ScheduleSettings,
    units: finopt_rig::table::UnitsName,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use finopt_rig::schedule::DemandRow;
    let Some(optimization) = problem.inner.optimization.as_ref() else {
        return Err(problem_error(format!(
            "{}: the problem has no [optimize] section (a map needs one)",
            problem.inner.name
        )));
    };
    let document = json_of(map, "map", 0)?;
    let points =
        finopt_solvers::map::MapPoints::from_json(&document).map_err(|e| PyValueError::new_err(format!("map: {e}")))?;
    finopt_rig::export::ProblemMatch::check(&document, &problem.source, "the map", force)
        .map_err(|e| PyValueError::new_err(e.to_string().replace("force the export", "force=True the export")))?;
    let units = export_units(units, problem.inner.ray_count());
    let rows: Vec<DemandRow> = schedule.iter().map(|&(t_s, thrust_n)| DemandRow { t_s, thrust_n }).collect();
    let fin = problem.inner.true_sign_fin().map_err(|e| problem_error(e.to_string()))?;
    let solve = OptimizeSettings::builder().build().map_err(value_error)?;
    let limits = &problem.inner.limits;
    // Ctrl-C stops a gait's solve within an iteration, the table within a few thousand rows.
    let export = interruptible(py, |stop| {
        let mut gait_for = |demand: f64, headroom: f64| {
            let mut observer = ProgressCallback::stop_only(stop);
            points
                .gait_for_observed(optimization, demand, &solve, headroom, &mut observer)
                .map(|(gait, _)| gait)
                .map_err(|e| e.to_string())
        };
        finopt_rig::schedule::export_schedule_until(&fin, limits, &rows, &mut gait_for, settings, &units, stop)
    })?
    .map_err(value_error)?;
    let dict = PyDict::new(py);
    for (name, column) in export.columns {
        match column {
            Column::Real(values) => dict.set_item(name, values.into_pyarray(py))?,
            Column::Counts(values) => dict.set_item(name, values.into_pyarray(py))?,
        }
    }
    dict.set_item("transitions", to_python(py, &export.transitions)?)?;
    Ok(dict)
}

/// Fits the model's coefficients (`fit`: keys of `drag_coefficient`, `added_mass_coefficient`,
/// `viscous_friction_nm_s_rad`, `coulomb_friction_nm`) to data files (paths: force series,
/// mean-thrust tables, rig logs), as `finopt calibrate`; `lag` is `"auto"` or seconds (a
/// number or its text), `gait`
/// the force series' motion (default: the problem's). Returns the report as a dict
/// (`coefficients` with values, standard errors and 95 % intervals, `datasets`, `disagreements`);
/// bad data raises `ValueError` naming the file, line and column.
#[pyfunction]
#[pyo3(signature = (problem, data, *, fit = vec!["drag_coefficient".to_string(), "added_mass_coefficient".to_string()], lag = "auto".to_string(), gait = None, cutoff_hz = 10.0, order = 4, torque_constant_nm_per_a = None))]
#[allow(clippy::too_many_arguments)] // Python keyword arguments, one per calibrate setting
fn calibrate<'py>(
    py: Python<'py>,
    problem: &Problem,
    #[pyo3(from_py_with = data_arg)] data: Vec<std::path::PathBuf>,
    #[pyo3(from_py_with = fit_arg)] fit: Vec<String>,
    #[pyo3(from_py_with = lag_arg)] lag: String,
    gait: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = cutoff_arg)] cutoff_hz: f64,
    #[pyo3(from_py_with = order_arg)] order: usize,
    #[pyo3(from_py_with = torque_constant_arg)] torque_constant_nm_per_a: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    use finopt_rig::calibrate::{CalibrationSettings, DataFile, Lag};
    let fit = finopt_rig::calibrate::parse_fit_list(&fit.join(",")).map_err(value_error)?;
    let lag = Lag::parse(&lag).map_err(value_error)?;
    let gait = gait.map(gait_of).transpose()?;
    let files = data
        .iter()
        .map(|path| {
            let text = finopt_problems::error::read_text(path).map_err(value_error)?;
            Ok(DataFile { name: path.display().to_string(), text })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let settings = CalibrationSettings {
        fit,
        lag,
        filter: finopt_rig::replay::ReplaySettings { cutoff_hz, order },
        torque_constant_nm_per_a,
    };
    let calibration = py
        .detach(|| finopt_rig::calibrate::calibrate(&problem.inner, &files, gait.as_ref(), &settings))
        .map_err(value_error)?;
    to_python(py, &calibration.report)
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
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(thrust_map, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    Ok(())
}
