//! The run-file reader against damage: 10,000 random damages of real run files (bit
//! flips, truncations, spliced ranges, edited record lengths, edited chunk headers),
//! with zero panics and zero aborts. Every result is either the intact frames, or a
//! damage report with every frame before the damage kept exactly as written; no damage
//! makes the reader allocate what a damaged length field asks for. The generator's seed
//! is fixed, so a failure reproduces.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sph_end_to_end::{case_file, scratch_dir, sph_cli};
use sph_io::RunFile;

/// A small run of `case` with `overrides`, a frame every record: the file's bytes.
fn run_file(case: &str, overrides: &[&str], dir: &Path) -> Vec<u8> {
    let path = dir.join(format!("{case}.mcap"));
    let case = case_file(case).display().to_string();
    let out = path.display().to_string();
    let mut args = vec!["run", case.as_str(), "--out", out.as_str()];
    for o in overrides {
        args.extend(["--set", o]);
    }
    let o = sph_cli(&args);
    assert_eq!(o.code, 0, "{}{}", o.stdout, o.stderr);
    std::fs::read(&path).unwrap()
}

/// (offset, opcode, length) of every top-level record after the magic.
fn records(bytes: &[u8]) -> Vec<(usize, u8, u64)> {
    let mut list = Vec::new();
    let mut offset = 8;
    while offset + 9 <= bytes.len() {
        let length = u64::from_le_bytes(bytes[offset + 1..offset + 9].try_into().unwrap());
        list.push((offset, bytes[offset], length));
        offset += 9 + length as usize;
    }
    list
}

/// How the damaged file read.
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord, Clone, Copy)]
enum Outcome {
    /// Read as it was written, no damage found.
    Intact,
    /// Damage reported, every message before it kept.
    Reported,
    /// Not an MCAP file any more (the magic bytes are gone).
    Refused,
}

/// One random damage of `original` (with its records), and what kind it was.
fn damage(rng: &mut fastrand::Rng, original: &[u8], list: &[(usize, u8, u64)]) -> (&'static str, Vec<u8>) {
    let mut bytes = original.to_vec();
    let n = bytes.len();
    match rng.usize(0..5) {
        0 => {
            for _ in 0..rng.usize(1..=4) {
                let at = rng.usize(0..n);
                bytes[at] ^= 1 << rng.u8(0..8);
            }
            ("bit flips", bytes)
        }
        1 => {
            bytes.truncate(rng.usize(0..n));
            ("truncation", bytes)
        }
        2 => {
            let len = rng.usize(1..4096.min(n / 2));
            let (from, to) = (rng.usize(0..n - len), rng.usize(0..n - len));
            let piece = bytes[from..from + len].to_vec();
            bytes[to..to + len].copy_from_slice(&piece);
            ("splice", bytes)
        }
        3 => {
            let (at, _, length) = list[rng.usize(0..list.len())];
            let value = match rng.usize(0..4) {
                0 => (1u64 << 58) + rng.u64(0..1 << 20),
                1 => rng.u64(..),
                2 => length.wrapping_add(rng.u64(1..16)),
                _ => length.saturating_sub(rng.u64(1..16)),
            };
            bytes[at + 1..at + 9].copy_from_slice(&value.to_le_bytes());
            ("length field", bytes)
        }
        _ => {
            // A chunk header: its uncompressed size, checksum, compression name's length
            // or compressed size (start time, end time, size, crc, name, compressed size).
            let chunks: Vec<usize> = list.iter().filter(|r| r.1 == 0x06).map(|r| r.0 + 9).collect();
            let at = chunks[rng.usize(0..chunks.len())];
            let name_length = u32::from_le_bytes(bytes[at + 28..at + 32].try_into().unwrap()) as usize;
            match rng.usize(0..4) {
                0 => bytes[at + 16..at + 24].copy_from_slice(&((1u64 << 58) + rng.u64(0..99)).to_le_bytes()),
                1 => bytes[at + 24..at + 28].copy_from_slice(&rng.u32(..).to_le_bytes()),
                2 => bytes[at + 28..at + 32].copy_from_slice(&rng.u32(..).to_le_bytes()),
                _ => {
                    let size = at + 32 + name_length;
                    bytes[size..size + 8].copy_from_slice(&rng.u64(..).to_le_bytes());
                }
            }
            ("chunk header", bytes)
        }
    }
}

/// Reads `bytes` and uses every part of the reader's interface; the outcome, checked
/// against the intact file's messages.
fn read(bytes: &[u8], intact: &RunFile) -> Outcome {
    let Ok(file) = RunFile::parse(bytes, Path::new("damaged.mcap")) else { return Outcome::Refused };
    let topic = |f: &RunFile, m: &sph_io::read::StoredMessage| f.channels[m.channel].topic.clone();
    assert!(file.messages.len() <= intact.messages.len(), "more messages than were written");
    for (got, want) in file.messages.iter().zip(&intact.messages) {
        assert!(
            got.log_time == want.log_time && got.data == want.data && topic(&file, got) == topic(intact, want),
            "a message that was not written came back (damage: {:?})",
            file.damage
        );
    }
    let complete = file.messages.len() == intact.messages.len();
    assert!(complete || file.damage.is_some(), "messages were lost without a damage report");
    // Every reading path answers, with a value or an error.
    for k in 0..file.frame_times().len() + 1 {
        let _ = file.particle_frame(k);
    }
    let _ = file.last_complete_state();
    let _ = file.diagnostics();
    let _ = file.time_range();
    let _ = file.frame_at_time(0.5);
    if let Some(&t) = file.frame_times().last() {
        let _ = file.checkpoint_at(t);
    }
    if file.damage.is_some() { Outcome::Reported } else { Outcome::Intact }
}

/// A moving fluid with walls and a static conduction scene, a few frames each.
fn run_files(dir: &Path) -> [Vec<u8>; 2] {
    [
        run_file("vahl-davis-cavity", &["resolution.spacing=0.1", "time.end=0.004", "time.output_interval=0.001"], dir),
        run_file("plate-conduction", &["resolution.spacing=0.04", "time.frame_interval=20"], dir),
    ]
}

/// Every record's opcode turned into every other one, one at a time: a record that
/// still parses as another kind (a chunk as a message index, a summary's channel or a
/// message index as a message) is found by the layout sph-cli writes, never read as
/// messages that were not written or as a file that lost messages unreported. The
/// random damages below met these only now and then (the files' bytes differ from run
/// to run with their wall times), so this test walks them all. Not every change is
/// reported: a summary schema read as a summary offset still parses and costs no
/// message (the chunks hold the schemas too), so the file reads as intact.
#[test]
fn every_record_read_as_another_kind_invents_or_loses_no_message() {
    let dir: PathBuf = scratch_dir("reader-opcodes");
    for original in run_files(&dir) {
        let intact = RunFile::parse(&original, Path::new("intact.mcap")).unwrap();
        assert!(intact.damage.is_none(), "{:?}", intact.damage);
        for (at, opcode, _) in records(&original) {
            for other in (0x01..=0x0f).filter(|&o| o != opcode) {
                let mut bytes = original.clone();
                bytes[at] = other;
                let outcome = std::panic::catch_unwind(|| read(&bytes, &intact));
                assert!(outcome.is_ok(), "opcode {opcode:#04x} at byte {at} read as {other:#04x}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ten_thousand_damaged_run_files_never_abort_or_panic() {
    let dir: PathBuf = scratch_dir("reader-fuzz");
    let files = run_files(&dir);
    let mut rng = fastrand::Rng::with_seed(0x005e_ed16);
    let mut counts: BTreeMap<(&str, Outcome), usize> = BTreeMap::new();
    let mut panics = 0;
    for k in 0..10_000 {
        let original = &files[k % files.len()];
        let intact = RunFile::parse(original, Path::new("intact.mcap")).unwrap();
        assert!(intact.damage.is_none() && intact.frame_times().len() >= 4);
        let list = records(original);
        let (kind, bytes) = damage(&mut rng, original, &list);
        match std::panic::catch_unwind(|| read(&bytes, &intact)) {
            Ok(outcome) => *counts.entry((kind, outcome)).or_insert(0) += 1,
            Err(_) => panics += 1,
        }
    }
    println!("reader fuzz: {counts:?}, {panics} panics");
    assert_eq!(panics, 0, "{counts:?}");
    let reported: usize = counts.iter().filter(|(k, _)| k.1 == Outcome::Reported).map(|(_, n)| n).sum();
    assert!(reported > 5_000, "most damages are found: {counts:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
