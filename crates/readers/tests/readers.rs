//! Every reader over the fuzz corpus (`fuzz/corpus/`), thousands of seeded random byte strings
//! and random mutations of valid files: no panic, whatever the input (each reader returns an
//! error or a value). The fuzz targets run the same functions for longer (fuzz/README.md).

use std::path::PathBuf;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models_readers as readers;

type Reader = fn(&[u8]) -> bool;

fn readers() -> Vec<(&'static str, Reader)> {
    vec![
        ("map_yaml", readers::map_yaml),
        ("map_image", readers::map_image),
        ("map_json", readers::map_json),
        ("scan_json", readers::scan_json),
        ("params_json", readers::params_json),
        ("landmarks_json", readers::landmarks_json),
        ("carmen", readers::carmen),
        ("mcap", readers::mcap),
        ("cdr", readers::cdr),
    ]
}

fn corpus(target: &str) -> Vec<Vec<u8>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files.iter().filter_map(|f| std::fs::read(f).ok()).collect()
}

/// A random edit of `seed`: flipped bits, inserted or deleted bytes, a truncation, a duplicated
/// run, or an interesting number written over a number.
fn mutate(seed: &[u8], rng: &mut StdRng) -> Vec<u8> {
    let mut out = seed.to_vec();
    for _ in 0..rng.random_range(1..4) {
        let n = out.len();
        match rng.random_range(0..6) {
            0 if n > 0 => {
                let i = rng.random_range(0..n);
                out[i] ^= 1 << rng.random_range(0..8);
            }
            1 => {
                let i = rng.random_range(0..=n);
                out.insert(i, rng.random());
            }
            2 if n > 0 => {
                out.remove(rng.random_range(0..n));
            }
            3 if n > 0 => out.truncate(rng.random_range(0..n)),
            4 if n > 1 => {
                let a = rng.random_range(0..n);
                let b = rng.random_range(a..n.min(a + 64));
                let run = out[a..b].to_vec();
                let at = rng.random_range(0..=out.len());
                out.splice(at..at, run);
            }
            _ => {
                let words: [&[u8]; 8] = [
                    b"1e308",
                    b"-1e308",
                    b"NaN",
                    b"0",
                    b"-1",
                    b"1e-300",
                    b"4294967296",
                    b"99999999999999999999",
                ];
                let w = words[rng.random_range(0..words.len())];
                if let Some(i) = out.iter().position(|c| c.is_ascii_digit()) {
                    let end = (i..out.len())
                        .find(|&j| !(out[j].is_ascii_digit() || out[j] == b'.'))
                        .unwrap_or(out.len());
                    out.splice(i..end, w.iter().copied());
                }
            }
        }
    }
    out
}

#[test]
fn every_reader_accepts_its_seed_files() {
    for (target, read) in readers() {
        let seeds = corpus(target);
        assert!(
            !seeds.is_empty(),
            "{target}: no seed files in fuzz/corpus/{target}"
        );
        // The seeds are valid inputs (not just inputs that do not crash): each is accepted.
        for (i, s) in seeds.iter().enumerate() {
            assert!(read(s), "{target}: seed {i} refused");
        }
    }
}

#[test]
fn random_bytes_and_mutations_never_panic() {
    let mut rng = StdRng::seed_from_u64(12);
    for (target, read) in readers() {
        let seeds = corpus(target);
        for _ in 0..2000 {
            let len = rng.random_range(0..256);
            let bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            read(&bytes);
        }
        // Text made of the formats' own tokens, so that parsing goes deep.
        let tokens: [&str; 32] = [
            "{",
            "}",
            "[",
            "]",
            ":",
            ",",
            " ",
            "\n",
            "\"",
            "null",
            "-1",
            "0",
            "1e308",
            "0.05",
            "255",
            "\"ranges\"",
            "\"angle_min\"",
            "\"data\"",
            "\"width\"",
            "\"resolution\"",
            "\"landmarks\"",
            "\"id\"",
            "image: m.pgm",
            "mode: raw",
            "origin: [0, 0, 0]",
            "P5",
            "FLASER",
            "ROBOTLASER1",
            "PARAM robot_frontlaser_offset",
            "\"z_hit\"",
            "-",
            "NaN",
        ];
        for _ in 0..2000 {
            let n = rng.random_range(0..40);
            let text: String = (0..n)
                .map(|_| tokens[rng.random_range(0..tokens.len())])
                .collect();
            read(text.as_bytes());
        }
        for seed in &seeds {
            for _ in 0..400 {
                read(&mutate(seed, &mut rng));
            }
        }
    }
}
