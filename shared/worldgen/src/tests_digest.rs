//! Reproducibility: the worlds of the old kinds without a variety are pinned
//! byte for byte (committed tuning sets name them as `gen:KINDS:SIZES:SEEDS`
//! or `vtm-worldgen --kind K --crossings N --seed S`). A change to the
//! generator that moves one of these digests re-draws those sets: do not.

use super::*;

/// FNV-1a, 64 bits: a stable digest of the world text (std's hasher may
/// change between Rust releases).
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The digests pinned before the variety option and the new kinds were
/// added (commit 2c89608's generator).
const PINNED: [(Kind, usize, u64, u64); 6] = [
    (Kind::Grid, 12, 3, 0x1f29_3baa_cc2a_3644),
    (Kind::Lattice, 30, 1, 0xe458_bef8_51a4_ce37),
    (Kind::Ring, 20, 2, 0x3085_8e11_7151_808e),
    (Kind::Garden, 40, 3, 0x7944_f89d_bec8_ae23),
    (Kind::Tree, 17, 4, 0x1c23_253c_16c9_d797),
    (Kind::Random, 60, 1, 0x0ad9_891d_6358_36aa),
];

/// Digest of every world of the set `gen:all:10,20,40,60:1-3`.
const PINNED_SET: u64 = 0xbfd5_83d2_3a51_5c66;

#[test]
fn old_kinds_draw_the_same_bytes_as_before() {
    let moved: Vec<String> = PINNED
        .iter()
        .filter_map(|&(kind, n, seed, want)| {
            let got = fnv1a(&generate(kind, n, seed).unwrap().toml);
            (got != want).then(|| format!("{} n={n} seed={seed}: {got:#x}", kind.name()))
        })
        .collect();
    assert!(moved.is_empty(), "moved: {moved:#?}");
}

#[test]
fn the_set_gen_all_10_20_40_60_1_3_is_unchanged() {
    let mut all = String::new();
    for kind in Kind::ALL {
        for n in [10, 20, 40, 60] {
            for seed in 1..=3 {
                all.push_str(&generate(kind, n, seed).unwrap().toml);
            }
        }
    }
    let got = fnv1a(&all);
    assert_eq!(got, PINNED_SET, "{got:#x}");
}
