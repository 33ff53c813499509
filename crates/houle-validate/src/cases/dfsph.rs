//! The DFSPH model (Bender & Koschier 2015, 2017) on the cases that
//! validate `wcsph`: the hydrostatic tank and the dam-break surge front,
//! with the same scenes, metrics and tolerances, and a time step set by the
//! flow speed instead of the speed of sound.

use super::{dam_break, hydrostatic};
use crate::{Case, CaseError, Mode, Output};

/// The hydrostatic tank with `dfsph`.
pub const HYDROSTATIC: Case = Case {
    name: "hydrostatic-dfsph",
    title: "Hydrostatic tank (dfsph, Adami et al. 2012 setup)",
    reference: "exact: p = ρ0·g·(H − y)",
    run: hydrostatic_case,
};

/// The dam break with `dfsph`.
pub const DAM_BREAK: Case = Case {
    name: "dam-break-dfsph",
    title: "Dam break with dfsph: surge front (column 1 × 2 m, tank 4 × 3 m)",
    reference: "Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244:312, n² = 2); Koshizuka & Oka 1996 (Nucl. Sci. Eng. 123:421), experiments",
    run: dam_break_case,
};

/// The `hydrostatic` preset (its `alpha` and `walls` keys are dfsph keys
/// too) with the model switched, through the wcsph case's own code.
fn hydrostatic_case(mode: Mode) -> Result<Output, CaseError> {
    hydrostatic::tank(
        mode,
        &["model.kind=dfsph".to_string()],
        "hydrostatic-dfsph",
        "dfsph",
    )
}

/// The `dam-break` case (resolutions, sampling, metrics, tolerances, the
/// release delay) on
/// `scenes/dam-break-dfsph.toml`: the same scene with `kind = "dfsph"`
/// (a scene file, not a bundled preset).
fn dam_break_case(mode: Mode) -> Result<Output, CaseError> {
    dam_break::front_case(
        mode,
        "scenes/dam-break-dfsph.toml",
        include_str!("../../../../scenes/dam-break-dfsph.toml"),
        "dfsph",
        "dam-break-dfsph-front",
    )
}
