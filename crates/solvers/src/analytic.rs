//! Small analytic problems with known optima, for testing solvers independently of fins.

use finopt_problems::nlp::{NlpProblem, NlpValues};
use finopt_problems::sparse::SparseRows;

/// An analytic problem: closures for the objective, the constraints and their derivatives.
pub struct AnalyticProblem {
    /// Name.
    pub name: String,
    /// Variable names.
    pub names: Vec<String>,
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
    /// Start point.
    pub start: Vec<f64>,
    /// The known maximizer.
    pub optimum: Vec<f64>,
    /// The known maximum.
    pub optimum_value: f64,
    /// Number of constraints.
    pub constraint_count: usize,
    /// `(objective, gradient, constraints, jacobian rows)` at x.
    #[allow(clippy::type_complexity)]
    pub function: fn(&[f64]) -> (f64, Vec<f64>, Vec<f64>, Vec<Vec<f64>>),
}

impl NlpProblem for AnalyticProblem {
    fn name(&self) -> &str {
        &self.name
    }
    fn variable_names(&self) -> &[String] {
        &self.names
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.lower
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.upper
    }
    fn start_point(&self) -> &[f64] {
        &self.start
    }
    fn constraint_count(&self) -> usize {
        self.constraint_count
    }
    fn values(&self, x: &[f64]) -> NlpValues {
        let (objective, _, constraints, _) = (self.function)(x);
        NlpValues { objective, constraints, gradient: None, jacobian: None, peak_curvature: None }
    }
    fn derivatives(&self, x: &[f64]) -> NlpValues {
        let (objective, gradient, constraints, rows) = (self.function)(x);
        let jacobian = SparseRows::from_dense_rows(x.len(), &rows);
        NlpValues { objective, constraints, gradient: Some(gradient), jacobian: Some(jacobian), peak_curvature: None }
    }
}

fn names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("x{i}")).collect()
}

/// Maximize `x + y` on the unit disk `x² + y² ≤ 1`, bounds [−2, 2]²: optimum (1/√2, 1/√2), √2,
/// with the constraint active.
pub fn linear_on_disk() -> AnalyticProblem {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    AnalyticProblem {
        name: "linear_on_disk".into(),
        names: names(2),
        lower: vec![-2.0, -2.0],
        upper: vec![2.0, 2.0],
        start: vec![-0.5, 0.3],
        optimum: vec![s, s],
        optimum_value: std::f64::consts::SQRT_2,
        constraint_count: 1,
        function: |x| {
            (x[0] + x[1], vec![1.0, 1.0], vec![x[0] * x[0] + x[1] * x[1] - 1.0], vec![vec![2.0 * x[0], 2.0 * x[1]]])
        },
    }
}

/// Maximize the negative Rosenbrock function `−(1 − x)² − 100(y − x²)²` within the disk
/// `x² + y² ≤ 1.5`, bounds [−1.5, 1.5]²: optimum on the circle, found to 30 digits by solving the
/// stationarity condition along it with mpmath: (0.907233960511089, 0.822755456314550),
/// value −0.00861565065990844.
pub fn rosenbrock_on_disk() -> AnalyticProblem {
    AnalyticProblem {
        name: "rosenbrock_on_disk".into(),
        names: names(2),
        lower: vec![-1.5, -1.5],
        upper: vec![1.5, 1.5],
        start: vec![-1.0, 1.0],
        optimum: vec![0.907_233_960_511_089_1, 0.822_755_456_314_55],
        optimum_value: -0.008_615_650_659_908_44,
        constraint_count: 1,
        function: |x| {
            let (a, b) = (1.0 - x[0], x[1] - x[0] * x[0]);
            let f = -(a * a) - 100.0 * b * b;
            let g = vec![2.0 * a + 400.0 * b * x[0], -200.0 * b];
            (f, g, vec![x[0] * x[0] + x[1] * x[1] - 1.5], vec![vec![2.0 * x[0], 2.0 * x[1]]])
        },
    }
}

/// A smooth concave problem with an inactive constraint and a bound active:
/// maximize `−(x − 3)² − (y + 0.5)²` within [0, 2] × [−1, 1] and `x − y ≤ 10`: optimum (2, −0.5), −1.
pub fn quadratic_at_bound() -> AnalyticProblem {
    AnalyticProblem {
        name: "quadratic_at_bound".into(),
        names: names(2),
        lower: vec![0.0, -1.0],
        upper: vec![2.0, 1.0],
        start: vec![0.5, 0.5],
        optimum: vec![2.0, -0.5],
        optimum_value: -1.0,
        constraint_count: 1,
        function: |x| {
            let f = -(x[0] - 3.0).powi(2) - (x[1] + 0.5).powi(2);
            let g = vec![-2.0 * (x[0] - 3.0), -2.0 * (x[1] + 0.5)];
            (f, g, vec![(x[0] - x[1]) / 10.0 - 1.0], vec![vec![0.1, -0.1]])
        },
    }
}

/// An infeasible problem: maximize `x` within [0, 1] subject to `x ≥ 2` (`1 − x/2 ≤ 0`).
pub fn infeasible() -> AnalyticProblem {
    AnalyticProblem {
        name: "infeasible".into(),
        names: names(1),
        lower: vec![0.0],
        upper: vec![1.0],
        start: vec![0.5],
        optimum: vec![f64::NAN],
        optimum_value: f64::NAN,
        constraint_count: 1,
        function: |x| (x[0], vec![1.0], vec![1.0 - x[0] / 2.0], vec![vec![-0.5]]),
    }
}
