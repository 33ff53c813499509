//! The validation cases, one module each, and their registry.

use crate::Case;

mod buchner;
mod cavity;
mod channel;
mod dam_break;
mod dfsph;
mod free_fall;
mod hydrostatic;
mod sloshing;
mod torricelli;

/// The dam-break front metrics, for benchmarks that judge another code's
/// front the same way.
pub use dam_break::{MAX_DELAY, best_delay, mean_abs_dz};

/// Every case, in report order.
pub static ALL: &[Case] = &[
    free_fall::CASE,
    hydrostatic::CASE,
    dam_break::CASE,
    buchner::CASE,
    channel::POISEUILLE,
    channel::COUETTE,
    torricelli::CASE,
    sloshing::CASE,
    cavity::CASE,
    dfsph::HYDROSTATIC,
    dfsph::DAM_BREAK,
];
