//! Surge dynamics (spec §4, paper Section V): the rays follow a prescribed motion and the surge
//! joint q0 is free,
//!
//! `M0 q̈0 + b0 q̇0 + kc0 sgn(q̇0) + ½ ρ C_d A_body q̇0|q̇0| = Fz(q, q̇, q̈, q̇0, q̈0)`,
//!
//! where the fin's thrust Fz depends on q̇0 through the normal velocity (`p0 = q̇1 − S q̇0/D`), so
//! the fin's own drag is inside Fz, and on q̈0 through the added mass, `Fz = Fz(q̈0 = 0) − m_a q̈0`
//! ([`crate::TwoRayUnit::surge_added_mass_kg`]), which moves to the left as `(M0 + m_a) q̈0`.
//! Everything on the left except the inertia is the *resistance* R of the carriage and body; with
//! Coulomb sticking (|q̇0| ≈ 0 and |Fz − b0 q̇0 − drag| ≤ kc0) the static friction takes whatever
//! value holds the carriage at rest, so always `M0 q̈0 = Fz − R`.
//!
//! This module gives the right-hand side (thrust and the stick law); integrating it over time is
//! finopt-rig's `selfprop`.

use crate::ModelError;
use crate::fin::Fin;
use crate::unit::UnitState;

/// Body drag `½ ρ C_d A_body q̇0|q̇0|` of the hull carried by the fin (ρ from the fin's fluid).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyDrag {
    /// Drag coefficient C_d of the body, dimensionless.
    pub drag_coefficient: f64,
    /// Frontal area A_body of the body, m².
    pub frontal_area_m2: f64,
}

/// A fin with its surge joint free: the fin, the carriage (from [`Fin::carriage`]) and an optional
/// body drag.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfPropulsion {
    fin: Fin,
    /// `½ ρ C_d A_body`, kg/m (0 without body drag).
    quadratic_drag_kg_m: f64,
    /// Velocity band |q̇0| below which the Coulomb sticking law applies, m/s.
    stick_velocity_m_s: f64,
}

impl SelfPropulsion {
    /// A fin with its carriage free and an optional body drag.
    pub fn new(fin: Fin, body_drag: Option<BodyDrag>) -> Result<Self, ModelError> {
        let mut quadratic = 0.0;
        if let Some(drag) = body_drag {
            for (key, v) in [("body_drag_coefficient", drag.drag_coefficient), ("body_area_m2", drag.frontal_area_m2)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ModelError::invalid(key, format!("must be a finite number ≥ 0 (got {v})")));
                }
            }
            let density = fin.units()[0].fluid().density_kg_m3;
            quadratic = 0.5 * density * drag.drag_coefficient * drag.frontal_area_m2;
        }
        Ok(Self { fin, quadratic_drag_kg_m: quadratic, stick_velocity_m_s: 1e-9 })
    }

    /// The fin.
    pub fn fin(&self) -> &Fin {
        &self.fin
    }

    /// The fin's surge force for ray angles, rates and accelerations and the surge velocity q̇0:
    /// Fz with the carriage not accelerating, and the fins' surge added mass (Fz falls by
    /// `m_a q̈0` when the carriage accelerates).
    pub fn thrust(
        &self,
        angles_rad: &[f64],
        rates_rad_s: &[f64],
        accelerations_rad_s2: &[f64],
        surge_velocity_m_s: f64,
    ) -> SurgeThrust {
        let n = self.fin.ray_count();
        assert!(
            angles_rad.len() == n && rates_rad_s.len() == n && accelerations_rad_s2.len() == n,
            "one angle, rate and acceleration per ray ({n})"
        );
        let mut out = SurgeThrust::default();
        for (k, unit) in self.fin.units().iter().enumerate() {
            let state = UnitState {
                surge_velocity_m_s,
                angles_rad: [angles_rad[k], angles_rad[k + 1]],
                rates_rad_s: [rates_rad_s[k], rates_rad_s[k + 1]],
                accelerations_rad_s2: [accelerations_rad_s2[k], accelerations_rad_s2[k + 1]],
                surge_acceleration_m_s2: 0.0,
            };
            out.at_rest_n += unit.forces(&state).force_n[2];
            out.added_mass_kg += unit.surge_added_mass_kg(angles_rad[k] - angles_rad[k + 1]);
        }
        out
    }

    /// The carriage's motion under `thrust` at velocity `v`: `(M0 + m_a) q̈0 = Fz(q̈0 = 0) − R`
    /// (Karnopp stick law in |v| ≤ stick band), with the resistance R and the fin's thrust
    /// `Fz = Fz(q̈0 = 0) − m_a q̈0`.
    pub fn surge_acceleration(&self, thrust: SurgeThrust, v: f64) -> SurgeMotion {
        let carriage = self.fin.carriage();
        let smooth = carriage.viscous_friction_n_s_m * v + self.quadratic_drag_kg_m * v * v.abs();
        let kc = carriage.coulomb_friction_n;
        let mass = carriage.mass_kg + thrust.added_mass_kg;
        let drive = thrust.at_rest_n;
        let resistance = if v.abs() <= self.stick_velocity_m_s {
            let driving = drive - smooth;
            if driving.abs() <= kc {
                // Stuck: static friction balances the drive.
                return SurgeMotion { acceleration_m_s2: 0.0, resistance_n: drive, thrust_n: drive };
            }
            smooth + kc * driving.signum()
        } else {
            smooth + kc * v.signum()
        };
        let acceleration = (drive - resistance) / mass;
        SurgeMotion {
            acceleration_m_s2: acceleration,
            resistance_n: resistance,
            thrust_n: drive - thrust.added_mass_kg * acceleration,
        }
    }
}

/// The fin's surge force at one instant ([`SelfPropulsion::thrust`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurgeThrust {
    /// Fz with the carriage not accelerating (q̈0 = 0), N.
    pub at_rest_n: f64,
    /// The fin's surge added mass m_a, kg.
    pub added_mass_kg: f64,
}

/// The carriage's motion at one instant ([`SelfPropulsion::surge_acceleration`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurgeMotion {
    /// Surge acceleration q̈0, m/s².
    pub acceleration_m_s2: f64,
    /// Resistance R of carriage and body, N.
    pub resistance_n: f64,
    /// The fin's thrust Fz at that acceleration, N.
    pub thrust_n: f64,
}
