//! Which seeds a dataset uses and which identities it holds out: pure functions of the command line, so a
//! dataset is reproduced by its `dataset.json` parameters alone.

use super::DatasetError;

/// Keeps the seed streams of identities and performances apart.
const IDENTITY_STREAM: u64 = 0x1DE7_171E_5EED_0001;
const PERFORMANCE_STREAM: u64 = 0x9E8F_0A11_5EED_0002;

/// splitmix64's output function (Steele, Lea, Flood 2014) applied to `state + γ`: one step of the
/// generator started at `state`.
pub fn splitmix64(state: u64) -> u64 {
    let mut z = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn derive(words: &[u64]) -> u64 {
    words.iter().fold(0, |h, &w| splitmix64(h ^ splitmix64(w)))
}

/// The identity seed of identity `index` of a dataset generated with `seed` (`Identity::from_seed` input).
pub fn identity_seed(seed: u64, index: u64) -> u64 {
    derive(&[seed, IDENTITY_STREAM, index])
}

/// The performance (and sensor: room, noise) seed of clip `clip` of identity `identity`.
pub fn performance_seed(seed: u64, identity: u64, clip: u64) -> u64 {
    derive(&[seed, PERFORMANCE_STREAM, identity, clip])
}

/// How many identities are held out: `requested`, else max(1, identities / 5). More than there are is an
/// error.
pub fn held_out_count(identities: u64, requested: Option<u64>) -> Result<u64, DatasetError> {
    let count = requested.unwrap_or_else(|| (identities / 5).max(1));
    if count > identities {
        return Err(DatasetError::Argument(format!("--held-out {count}: there are only {identities} identities")));
    }
    Ok(count)
}

/// The held-out identities are the first `held_out` indices (`index < held_out`): a run with more
/// `--identities` and the same `--held-out` holds out the same people, so a held-out identity never becomes
/// a training one.
pub fn is_held_out(index: u64, held_out: u64) -> bool {
    index < held_out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // The reference generator seeded with 0 yields 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, …
        // (Vigna's splitmix64.c; state advances by γ before each output).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn seeds_differ_across_identities_clips_and_dataset_seeds() {
        let mut all = std::collections::BTreeSet::new();
        for seed in [1, 2] {
            for i in 0..20 {
                assert!(all.insert(identity_seed(seed, i)));
                for c in 0..5 {
                    assert!(all.insert(performance_seed(seed, i, c)));
                }
            }
        }
        assert_eq!(identity_seed(1, 3), identity_seed(1, 3));
    }

    #[test]
    fn held_out_rule() {
        assert_eq!(held_out_count(10, None).unwrap(), 2);
        assert_eq!(held_out_count(2, None).unwrap(), 1);
        assert_eq!(held_out_count(1, None).unwrap(), 1);
        assert_eq!(held_out_count(10, Some(0)).unwrap(), 0);
        assert!(held_out_count(3, Some(4)).is_err());
        let flags: Vec<bool> = (0..5).map(|i| is_held_out(i, 2)).collect();
        assert_eq!(flags, [true, true, false, false, false]);
        assert!(!(0..5).any(|i| is_held_out(i, 0)));
    }
}
