//! finopt-problems: problem files (TOML) describing a fin, its fluid and a gait.
