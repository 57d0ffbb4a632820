//! The servo position encoding flags, shared by `export --units servo` (writing counts) and
//! `replay` (reading them back).

use finopt_rig::export::ServoSettings;

/// The servo's position encoding: `count = round(centre + direction · q · counts/range)`.
#[derive(Debug, clap::Args)]
pub struct ServoArgs {
    /// Servo position counts over --servo-range-deg (Herkulex DRS-0201: 1024).
    #[arg(long, value_name = "COUNTS", default_value_t = 1024)]
    pub servo_counts: u32,

    /// Angle spanned by --servo-counts, degrees (DRS-0201: 320).
    #[arg(long, value_name = "DEG", default_value_t = 320.0, allow_negative_numbers = true)]
    pub servo_range_deg: f64,

    /// Servo count at q = 0 (DRS-0201: 512).
    #[arg(long, value_name = "COUNT", default_value_t = 512.0, allow_negative_numbers = true)]
    pub servo_centre: f64,

    /// Direction of each ray's servo, +1 or −1, comma-separated, one per ray [default: all +1].
    #[arg(long, value_name = "D1,D2,...", value_delimiter = ',', allow_negative_numbers = true)]
    pub servo_direction: Option<Vec<i32>>,
}

impl ServoArgs {
    /// The encoding for a fin of `ray_count` rays (checked by its users).
    pub fn settings(&self, ray_count: usize) -> ServoSettings {
        ServoSettings {
            counts: self.servo_counts,
            range_deg: self.servo_range_deg,
            centre: self.servo_centre,
            direction: self.servo_direction.clone().unwrap_or_else(|| vec![1; ray_count]),
        }
    }
}
