//! No input file makes softgran panic: random text and mutated valid scenes
//! either load or give an input error; what loads derives its constants and
//! (when small) builds its initial state without panicking.

use proptest::prelude::*;
use softgran::derived::Derived;
use softgran::scene::Scene;

const BASE: &[&str] = &[
    "version = 1",
    "[material]",
    "radius = 0.5e-3",
    "density = 2500.0",
    "youngs_modulus = 1.0e7",
    "poisson_ratio = 0.3",
    "[box]",
    "n_particles = 60",
    "volume_fraction = 0.1",
    "aspect = [1.0, 1.0, 2.0]",
    "boundary = [\"periodic\", \"periodic\", \"walls\"]",
    "[piston]",
    "axis = \"z\"",
    "speed = 2.5",
    "[initial]",
    "placement = \"random\"",
    "temperature_star = 1e-4",
    "seed = 1",
    "[engine]",
    "mode = \"hybrid\"",
    "substeps = 50",
    "dem_steps_per_contact = 50",
    "[run]",
    "equilibrate = { free_times = 20 }",
    "duration = { free_times = 200 }",
    "[output]",
    "dir = \"results/fuzz\"",
    "sample_every = { free_times = 1 }",
];

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "0.5",
    "0.74",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "\"text\"",
    "\"\"",
    "true",
    "false",
    "[]",
    "[1.0, 2.0]",
    "[1.0, 2.0, 3.0]",
    "[\"walls\", \"walls\", \"walls\"]",
    "{ seconds = 1 }",
    "{ free_times = -1 }",
    "{ collisions_per_particle = 3 }",
    "{}",
    "\"lattice\"",
    "\"dem\"",
    "\"hard\"",
    "\"x\"",
    "18446744073709551615",
    "-9223372036854775808",
    "9999999999",
];

fn exercise(text: &str) {
    if let Ok(scene) = Scene::from_toml_str(text, "fuzz.toml", &[]) {
        let derived = Derived::new(&scene);
        let _ = softgran::cli::check::report(&scene, &derived);
        if scene.domain.n_particles <= 2000 {
            let _ = softgran::init::initial_state(&scene, &derived, "fuzz.toml");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        exercise(&text);
    }

    #[test]
    fn mutated_scenes_never_panic(
        edits in proptest::collection::vec((0..BASE.len(), 0..VALUES.len(), 0..4u8), 1..5)
    ) {
        let mut lines: Vec<String> = BASE.iter().map(|s| s.to_string()).collect();
        for (line, value, op) in edits {
            let line = line.min(lines.len().saturating_sub(1));
            match op {
                // Replace the value of a key.
                0 | 1 => {
                    if let Some((key, _)) = lines[line].split_once('=') {
                        lines[line] = format!("{}= {}", key, VALUES[value]);
                    }
                }
                // Delete a line.
                2 => { if lines.len() > 1 { lines.remove(line); } }
                // Insert an unknown or duplicated key.
                _ => lines.insert(line, format!("extra_{value} = {}", VALUES[value])),
            }
        }
        exercise(&lines.join("\n"));
    }
}

#[test]
fn base_scene_is_valid() {
    Scene::from_toml_str(&BASE.join("\n"), "base.toml", &[]).unwrap();
}
