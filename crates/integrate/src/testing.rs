//! Small scenes for the unit tests of the time loop.

use sph_setup::{Case, Setup, build_scene};

/// A 10 × 10 plate of steel, edges at 100 °C (static conduction).
pub const PLATE: &str = r#"
[case]
name = "small plate"
dimension = 2
[domain]
min = [0.0, 0.0]
max = [0.1, 0.1]
[resolution]
spacing = 0.01
[[material]]
name = "steel"
density = 7850.0
heat_capacity = 460.0
thermal_conductivity = 52.0
[initial]
material = "steel"
temperature = 0.0
[walls]
x_min = { thermal = "fixed_temperature", temperature = 100.0 }
x_max = { thermal = "fixed_temperature", temperature = 100.0 }
y_min = { thermal = "fixed_temperature", temperature = 100.0 }
y_max = { thermal = "fixed_temperature", temperature = 100.0 }
[time]
end = 20.0
output_interval = 2.0
"#;

/// A periodic box of water with a moving band (a fluid without walls).
pub const BOX: &str = r#"
[case]
name = "small box"
dimension = 2
[domain]
min = [0.0, 0.0]
max = [0.06, 0.06]
[resolution]
spacing = 0.005
kernel = "wendland_c2"
smoothing_length_ratio = 1.5
[[material]]
name = "water"
density = 1000.0
heat_capacity = 4181.0
thermal_conductivity = 0.6
viscosity = 0.01
[initial]
material = "water"
temperature = 20.0
[[region]]
min = [0.0, 0.02]
max = [0.06, 0.04]
velocity = [0.05, 0.0]
[walls]
periodic = ["x", "y"]
[fluid]
gravity = [0.0, 0.0]
equation_of_state = { kind = "linear", sound_speed = 1.0 }
[time]
end = 0.1
dt = 0.001
output_interval = 0.01
"#;

/// The scene of case `text` with `overrides`.
pub fn setup<const D: usize>(text: &str, overrides: &[&str]) -> Setup<D> {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let case = Case::from_toml(text, "test.toml", &overrides).expect("the test case is valid");
    build_scene::<D>(&case, "test.toml").expect("the test scene builds")
}
