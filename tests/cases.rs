//! Every shipped case validates; no case file, however malformed, makes the program panic.

use sph_end_to_end::{scratch_dir, shipped_cases, sph_cli};

#[test]
fn every_shipped_case_passes_check() {
    let cases = shipped_cases();
    assert!(cases.len() >= 4, "cases/ holds the verification scenes");
    for case in cases {
        let path = case.to_str().unwrap();
        let o = sph_cli(&["check", path]);
        assert_eq!(o.code, 0, "{path}: {}", o.stderr);
        assert!(o.stdout.contains("is valid") && o.stdout.contains("chosen dt"), "{}", o.stdout);
    }
}

#[test]
fn bad_input_exits_2_naming_file_and_key() {
    let o = sph_cli(&["check", "cases/does-not-exist/does-not-exist.toml"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("does-not-exist.toml") && o.stderr.contains("cannot read"), "{}", o.stderr);
    let plate = sph_end_to_end::repo_root().join("cases/plate-conduction/plate-conduction.toml");
    let o = sph_cli(&["run", plate.to_str().unwrap(), "--set", "resolution.spacing=-1"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("plate-conduction.toml") && o.stderr.contains("resolution.spacing"), "{}", o.stderr);
    let o = sph_cli(&["run"]);
    assert_eq!(o.code, 2, "usage errors exit 2");
}

/// Mutations of a case text: the kinds of damage a hand-edited file suffers.
fn mutate(text: &str, rng: &mut fastrand_lite::Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let pick = |rng: &mut fastrand_lite::Rng, n: usize| rng.below(n.max(1));
    match rng.below(8) {
        0 => {
            let i = pick(rng, lines.len());
            lines.remove(i);
        }
        1 => {
            let i = pick(rng, lines.len());
            let line = lines[i].clone();
            lines.insert(i, line);
        }
        2 | 3 => {
            // Replace a number with a hostile value.
            const VALUES: [&str; 14] = [
                "0", "-1", "0.0", "-0.005", "1e300", "-1e-300", "nan", "inf", "-inf", "1e-9", "\"x\"", "true", "[]",
                "[1.0]",
            ];
            let numeric: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains('=') && lines[i].chars().any(|c| c.is_ascii_digit()))
                .collect();
            if !numeric.is_empty() {
                let i = numeric[pick(rng, numeric.len())];
                let (key, _) = lines[i].split_once('=').unwrap();
                lines[i] = format!("{key}= {}", VALUES[pick(rng, VALUES.len())]);
            }
        }
        4 => {
            let (a, b) = (pick(rng, lines.len()), pick(rng, lines.len()));
            lines.swap(a, b);
        }
        5 => {
            let i = pick(rng, lines.len());
            lines.insert(
                i,
                ["[[material]]", "bogus = 1", "[walls]", "x_min = 3", "[[probe]]", "=", "[", "\"\"\""][pick(rng, 8)]
                    .into(),
            );
        }
        6 => {
            // Truncate mid-file.
            let joined = lines.join("\n");
            let mut cut = pick(rng, joined.len());
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
        _ => {
            let i = pick(rng, lines.len());
            let mut chars: Vec<char> = lines[i].chars().collect();
            if !chars.is_empty() {
                let at = pick(rng, chars.len());
                chars[at] = ['{', '}', '[', ']', '"', '=', '.', '-', '9'][pick(rng, 9)];
            }
            lines[i] = chars.into_iter().collect();
        }
    }
    lines.join("\n")
}

/// A tiny deterministic generator, so the test needs no extra dependency.
mod fastrand_lite {
    pub struct Rng(u64);
    impl Rng {
        pub fn new(seed: u64) -> Self {
            Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        pub fn below(&mut self, n: usize) -> usize {
            // xorshift64*
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 33) as usize % n.max(1)
        }
    }
}

#[test]
fn mutated_cases_never_panic() {
    let dir = scratch_dir("fuzz");
    let mut rng = fastrand_lite::Rng::new(2026);
    let originals: Vec<String> = shipped_cases().iter().map(|p| std::fs::read_to_string(p).unwrap()).collect();
    let (mut accepted, mut refused) = (0, 0);
    for round in 0..400 {
        let mut text = originals[round % originals.len()].clone();
        for _ in 0..1 + rng.below(3) {
            text = mutate(&text, &mut rng);
        }
        let file = dir.join(format!("mutant-{round}.toml"));
        std::fs::write(&file, &text).unwrap();
        let path = file.to_str().unwrap();
        // Keep accepted mutants small so the test stays quick.
        let result = std::panic::catch_unwind(|| sph_cli(&["check", path, "--set", "resolution.max_particles=200000"]));
        let o = result.unwrap_or_else(|_| panic!("sph-cli check panicked on this case:\n{text}"));
        match o.code {
            0 => accepted += 1,
            2 => {
                refused += 1;
                assert!(o.stderr.contains(path), "an error must name the file: {}", o.stderr);
            }
            code => panic!("unexpected exit code {code} for\n{text}\n{}", o.stderr),
        }
    }
    assert!(
        accepted > 20 && refused > 100,
        "accepted {accepted}, refused {refused}: the mutations exercise both paths"
    );
}

/// Eq. 10 takes T in °C and has no pressure at 0 °C: a case that sets a temperature
/// at or below it is refused, naming the key.
#[test]
fn temperature_eos_refuses_temperatures_at_or_below_zero_celsius() {
    let cavity = sph_end_to_end::repo_root().join("cases/peacock-cavity/peacock-cavity.toml");
    let cavity = cavity.to_str().unwrap();
    for (set, key) in [
        ("walls.x_max.temperature=0.0", "walls.x_max.temperature"),
        ("initial.temperature=-5.0", "initial.temperature"),
    ] {
        let o = sph_cli(&["check", cavity, "--set", set]);
        assert_eq!(o.code, 2, "{set}: {}", o.stdout);
        assert!(o.stderr.contains(key) && o.stderr.contains("0 °C") && o.stderr.contains("eq. 10"), "{}", o.stderr);
    }
    let o = sph_cli(&["check", cavity, "--set", "fluid.equation_of_state.coefficient=-0.01"]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("fluid.equation_of_state.coefficient"), "{}", o.stderr);
}
