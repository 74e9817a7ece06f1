//! The random stream every optimizer of the crate draws from, positioned by `(seed, run, generation)`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Number of ChaCha8 words reserved for one generation (2^40, far more than any generation draws).
const WORDS_PER_GENERATION_LOG2: u32 = 40;

/// The random number generator of one generation: ChaCha8 keyed by `seed`, on stream `run`, positioned at word
/// `generation * 2^40`.
///
/// Every generation draws from its own non-overlapping segment, so generation `k` can be reproduced without
/// replaying generations `0..k` (this is what makes checkpoint/resume exact), and the draws happen on the
/// calling thread, so a result does not depend on how the evaluator spreads its work. Generations up to 2^28
/// are distinct.
pub fn generation_rng(seed: u64, run: u64, generation: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(run);
    rng.set_word_pos(u128::from(generation) << WORDS_PER_GENERATION_LOG2);
    rng
}
