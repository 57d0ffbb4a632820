//! Gauss–Legendre rules on [−1, 1], computed once by Newton iteration on P_n.

/// An n-point Gauss–Legendre rule on [−1, 1]: exact for polynomials of degree ≤ 2n − 1.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussLegendre {
    /// Abscissae in (−1, 1), ascending.
    pub nodes: Vec<f64>,
    /// Weights, summing to 2.
    pub weights: Vec<f64>,
}

impl GaussLegendre {
    /// Builds the `points`-point rule (points ≥ 1) to full double precision.
    pub fn new(points: usize) -> Self {
        assert!(points >= 1, "a Gauss–Legendre rule needs at least one point");
        let n = points;
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        for i in 0..n.div_ceil(2) {
            // Tricomi's initial guess for the i-th largest root, then Newton on P_n.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut derivative = 0.0;
            for _ in 0..100 {
                let (p, dp) = legendre_with_derivative(n, x);
                derivative = dp;
                let step = p / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre_with_derivative(n, x);
            if dp.is_finite() {
                derivative = dp;
            }
            let weight = 2.0 / ((1.0 - x * x) * derivative * derivative);
            nodes[n - 1 - i] = x;
            nodes[i] = -x;
            weights[n - 1 - i] = weight;
            weights[i] = weight;
        }
        Self { nodes, weights }
    }

    /// Number of points of the rule.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True for a rule without points (never built by [`GaussLegendre::new`]).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Integrates `f` over `[lower, upper]`.
    pub fn integrate(&self, lower: f64, upper: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
        let half = 0.5 * (upper - lower);
        let mid = 0.5 * (upper + lower);
        let sum: f64 = self.nodes.iter().zip(&self.weights).map(|(x, w)| w * f(mid + half * x)).sum();
        sum * half
    }
}

/// Legendre polynomial P_n(x) and its derivative, by the three-term recurrence.
fn legendre_with_derivative(n: usize, x: f64) -> (f64, f64) {
    let mut previous = 1.0;
    let mut current = x;
    for k in 2..=n {
        let k = k as f64;
        let next = ((2.0 * k - 1.0) * x * current - (k - 1.0) * previous) / k;
        previous = current;
        current = next;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let n = n as f64;
    let derivative = n * (x * current - previous) / (x * x - 1.0);
    (current, derivative)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_of_degree_2n_minus_1_exactly() {
        for n in 1..=20 {
            let rule = GaussLegendre::new(n);
            assert!((rule.weights.iter().sum::<f64>() - 2.0).abs() < 1e-14);
            let degree = 2 * n - 1;
            // ∫_0^1 x^d dx = 1/(d+1)
            let value = rule.integrate(0.0, 1.0, |x| x.powi(degree as i32));
            assert!((value - 1.0 / (degree as f64 + 1.0)).abs() < 1e-14, "n = {n}: {value}");
        }
    }

    #[test]
    fn converges_on_a_smooth_non_polynomial() {
        let rule = GaussLegendre::new(12);
        let value = rule.integrate(0.0, 1.0, f64::exp);
        assert!((value - (std::f64::consts::E - 1.0)).abs() < 1e-15);
    }
}
