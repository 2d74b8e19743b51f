//! One random stream per component, derived from the run's seed, so that every component
//! draws the same numbers whether it runs in the in-process experiment or in its own process.

/// The components that draw random numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Action selection (Algorithm 1, line 5).
    Learner,
    /// The simulated EMG noise.
    Emg,
    /// The physical joint's jitter.
    Arm,
    /// The simulated teacher.
    Teacher,
}

impl Stream {
    fn id(self) -> u64 {
        match self {
            Self::Learner => 1,
            Self::Emg => 2,
            Self::Arm => 3,
            Self::Teacher => 4,
        }
    }
}

/// The seed of `stream` in a run seeded by `seed` (SplitMix64 finalizer over both).
pub fn stream_seed(seed: u64, stream: Stream) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ stream.id().wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of `stream` for joint `joint` of a run seeded by `seed`: the run's own stream for
/// the first joint (so one joint draws what the paper's one joint drew), one of its own for
/// each other.
pub fn joint_seed(seed: u64, stream: Stream, joint: usize) -> u64 {
    let first = stream_seed(seed, stream);
    if joint == 0 { first } else { stream_seed(first ^ joint as u64, stream) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_between_components_and_seeds() {
        let all = [Stream::Learner, Stream::Emg, Stream::Arm, Stream::Teacher];
        let mut seen = std::collections::HashSet::new();
        for seed in 0..100 {
            for s in all {
                assert!(seen.insert(stream_seed(seed, s)));
            }
        }
        assert_eq!(stream_seed(7, Stream::Emg), stream_seed(7, Stream::Emg));
        let joints: std::collections::HashSet<u64> = (0..8).map(|j| joint_seed(7, Stream::Arm, j)).collect();
        assert_eq!(joints.len(), 8);
        assert_eq!(joint_seed(7, Stream::Arm, 0), stream_seed(7, Stream::Arm));
    }
}
