//! The bundled TNS-0 No. 2 description with the dynamics: it loads, its inertia is accepted, and its
//! rods' hysteresis loss per cycle is the figure docs/commands.md reports beside the paper's 1.9e-6 J.

use std::path::Path;

use calval::dynamics::{AttitudeModel, DynamicsSettings, RodSet};
use calval::spacecraft::Spacecraft;

const H_CYCLE_A_M: f64 = 40.0; // the paper's geomagnetic field strength along the rods
const PAPER_LOSS_J: f64 = 1.9e-6;

#[test]
fn bundled_rod_set_loss_per_cycle() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&path).unwrap();
    assert!(AttitudeModel::new(&sc, DynamicsSettings::default()).is_ok());
    let loss_j = RodSet::from_spacecraft(&sc)
        .unwrap()
        .loss_per_cycle_j(H_CYCLE_A_M);
    println!(
        "TNS-0 No. 2 rod set: {loss_j:.3e} J per cycle at {H_CYCLE_A_M} A/m (paper {PAPER_LOSS_J:e} J)"
    );
    // Same order as the paper's figure; docs/commands.md reports 3.0e-6 J.
    assert!((loss_j - 3.0e-6).abs() < 0.05e-6, "{loss_j:e}");
    assert!(loss_j / PAPER_LOSS_J > 0.5 && loss_j / PAPER_LOSS_J < 2.0);
}
