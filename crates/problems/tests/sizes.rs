//! Sizes taken from a file that cannot fit are refused, naming the key, before anything of that
//! size is allocated (each of these used to panic or abort on allocation).

use finopt_problems::Problem;
use finopt_problems::gait::Gait;

fn eight_ray_fourier_with(from: &str, to: &str) -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/eight_ray_fourier.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from}");
    text.replace(from, to)
}

#[test]
fn huge_problem_sizes_name_the_key() {
    for (from, to, key) in [
        ("ray_count = 8", "ray_count = 18446744073709551615", "fin.ray_count"),
        ("ray_count = 8", "ray_count = 100000000000", "fin.ray_count"),
        ("samples_per_period = 64", "samples_per_period = 1000000000", "optimize.samples_per_period"),
        ("samples_per_period = 64", "samples_per_period = 18446744073709551615", "optimize.samples_per_period"),
        ("harmonics = 3", "harmonics = 1000000000", "optimize.harmonics"),
        ("harmonics = 3", "harmonics = 100000", "optimize.harmonics"),
    ] {
        let error = Problem::from_toml_str(&eight_ray_fourier_with(from, to), "<test>", "x").unwrap_err().to_string();
        // A ray count beyond MAX_RAYS is refused by that cap before its memory is estimated.
        let reason = if key == "fin.ray_count" { "at most 1024 rays" } else { "of memory, more than" };
        assert!(error.contains(key) && error.contains(reason), "{to}: {error}");
    }
}

#[test]
fn huge_gait_sizes_name_the_key() {
    let cases = [
        (
            r#"{"family":"fourier","ray_count":18446744073709551615,"harmonics":18446744073709551615,"frequency_hz":2,"parameters":{}}"#,
            "ray_count",
        ),
        (r#"{"family":"fourier","ray_count":2,"harmonics":1000000000,"frequency_hz":2,"parameters":{}}"#, "harmonics"),
        (r#"{"family":"per-ray-sine","ray_count":1000000000,"frequency_hz":2,"parameters":{}}"#, "ray_count"),
    ];
    for (text, key) in cases {
        let error = Gait::from_json_str(text).unwrap_err();
        assert_eq!(error.key, key, "{text}: {error}");
    }
}
