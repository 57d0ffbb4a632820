//! The exact Lagrangian Hessian against central differences of the exact Lagrangian gradient
//! (the objective gradient and the Jacobian rows, themselves checked against differences of the
//! values elsewhere), at limits at the samples and at every instant.

use finopt_problems::Problem;
use finopt_problems::hessian::HessianUnsupported;
use finopt_problems::optimization::{EvaluationRequest, LimitMode, OptimizationProblem};

fn load(name: &str) -> OptimizationProblem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Problem::from_path(path).unwrap().optimization.unwrap()
}

/// A small deterministic generator (64-bit LCG), uniform in [lo, hi).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// `w ∇f + Σ λ_r ∇c_r` from the problem's exact first derivatives.
fn lagrangian_gradient(
    problem: &OptimizationProblem,
    x: &[f64],
    weight: f64,
    multipliers: &[(usize, f64)],
) -> Vec<f64> {
    let evaluation = problem.evaluate(x, &EvaluationRequest::derivatives());
    let mut gradient: Vec<f64> = evaluation.objective_gradient.unwrap().iter().map(|g| weight * g).collect();
    let jacobian = evaluation.jacobian.unwrap();
    for &(row, lambda) in multipliers {
        jacobian.add_row_to(row, lambda, &mut gradient);
    }
    gradient
}

fn check(problem: &OptimizationProblem, seed: u64) -> f64 {
    let mut rng = Lcg(seed);
    let nv = problem.variable_count();
    let x: Vec<f64> = problem.start.iter().map(|v| v + rng.uniform(-3.0, 3.0)).collect();
    // Multipliers on the ten rows nearest their limits (torques, angles, separations), and the
    // SQP's objective weight −1.
    let values = problem.evaluate(&x, &EvaluationRequest::values()).constraints;
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|a, b| values[*b].total_cmp(&values[*a]));
    let multipliers: Vec<(usize, f64)> = order.iter().take(10).map(|&r| (r, rng.uniform(0.2, 1.0))).collect();
    let weight = -1.0;
    let analytic = problem.lagrangian_hessian(&x, weight, &multipliers).unwrap();
    let mut numeric = vec![0.0; nv * nv];
    // (Steps of 1e-3°: the peak rows' gradients carry ~1e-9 of noise from locating the peak,
    // so much smaller steps measure the noise; the truncation error at this step is far below.)
    for j in 0..nv {
        let step = 1e-3 * x[j].abs().max(1.0);
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[j] += step;
        minus[j] -= step;
        let (gp, gm) = (
            lagrangian_gradient(problem, &plus, weight, &multipliers),
            lagrangian_gradient(problem, &minus, weight, &multipliers),
        );
        for i in 0..nv {
            numeric[i * nv + j] = (gp[i] - gm[i]) / (plus[j] - minus[j]);
        }
    }
    let scale = numeric.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let mut worst: f64 = 0.0;
    for i in 0..nv {
        for j in 0..nv {
            let error = (analytic[i * nv + j] - numeric[i * nv + j]).abs() / scale;
            worst = worst.max(error);
            assert!(
                error <= 1e-4,
                "{:?}: H[{i}][{j}] = {} vs FD {} ({error:e} of {scale:e})",
                problem.limit_mode,
                analytic[i * nv + j],
                numeric[i * nv + j]
            );
        }
    }
    worst
}

#[test]
fn lagrangian_hessian_matches_central_differences_of_the_gradient() {
    let continuous = load("eight_ray_fourier");
    assert_eq!(continuous.limit_mode, LimitMode::Continuous);
    let worst_continuous = check(&continuous, 7);
    let sampled = continuous.clone().with_limit_mode(LimitMode::Sampled);
    let worst_sampled = check(&sampled, 8);
    println!(
        "Lagrangian Hessian vs differences: worst {worst_continuous:.2e} (continuous), {worst_sampled:.2e} (sampled)"
    );
}

/// The same with the added mass (C_a = 1): the units' Hessians then couple angles and rates to
/// the accelerations, chained through the gait's `∂q̈/∂x`.
#[test]
fn lagrangian_hessian_with_added_mass_matches_central_differences_of_the_gradient() {
    let paper = load("eight_ray_fourier");
    let fluid = finopt_model::FluidParams { added_mass_coefficient: 1.0, ..*paper.fin.fluid() };
    let continuous = paper.with_fluid(fluid).unwrap();
    let worst_continuous = check(&continuous, 9);
    let worst_sampled = check(&continuous.clone().with_limit_mode(LimitMode::Sampled), 10);
    println!("with added mass: worst {worst_continuous:.2e} (continuous), {worst_sampled:.2e} (sampled)");
}

/// Under an uncertainty box each torque row is played on its vertex's fin: the Hessian weighs
/// each vertex fin's second derivatives (the friction's too, smoothed).
#[test]
fn lagrangian_hessian_over_an_uncertainty_box_matches_central_differences_of_the_gradient() {
    use finopt_model::{Coefficient, CoefficientBox, CoefficientInterval};
    let mut problem = load("eight_ray_fourier");
    let interval = |coefficient, low, high| CoefficientInterval { coefficient, low, high };
    let b = CoefficientBox::new(vec![
        interval(Coefficient::Drag, 2.5, 3.1),
        interval(Coefficient::AddedMass, 0.8, 1.2),
        interval(Coefficient::CoulombFriction, 0.0005, 0.002),
    ])
    .unwrap();
    problem.limits.uncertainty = Some(b);
    let worst_continuous = check(&problem, 11);
    let worst_sampled = check(&problem.clone().with_limit_mode(LimitMode::Sampled), 12);
    println!("over a box: worst {worst_continuous:.2e} (continuous), {worst_sampled:.2e} (sampled)");
}

#[test]
fn the_sine_families_have_no_exact_hessian_here() {
    let problem = load("eight_ray_sine");
    let x = problem.start.clone();
    assert_eq!(problem.lagrangian_hessian(&x, -1.0, &[]), Err(HessianUnsupported::Family));
}
