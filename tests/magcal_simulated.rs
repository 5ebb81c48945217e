//! The magnetometer calibration on the simulator's one-orbit tumbling pass (full dynamics, every
//! sensor error of the scenario, 1 % missing cells), against the truth the simulator wrote.

use calval::pipeline::{PassContext, calibrate_pass};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use nalgebra::{Matrix3, SymmetricEigen};

const BIAS_TOL_NT: f64 = 50.0; // issue 4 budget per axis
const BIAS_SIGMAS: f64 = 3.0; // and within 3 reported sigma
const MATRIX_TOL: f64 = 2e-3; // issue 4 budget per element of the observable part

#[test]
fn tumbling_orbit_recovers_bias_and_matrix() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let sc_path = root.join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&sc_path).unwrap();
    let scenario =
        Scenario::read(&root.join("fixtures/scenarios/tumble-orbit-2017-08-23.toml")).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    let dir = tempfile::tempdir().unwrap();
    pass.write(dir.path(), &sc).unwrap();
    let mut ctx = PassContext::load(
        &sc_path,
        &dir.path().join("telemetry.csv"),
        Some(&scenario.tle),
    )
    .unwrap();
    let cal = calibrate_pass(&mut ctx, None).unwrap();
    let truth = &pass.truth.magnetometer;
    for a in 0..3 {
        let err = (cal.bias_nt[a] - truth.bias_nt[a]).abs();
        assert!(
            err < BIAS_TOL_NT && err < BIAS_SIGMAS * cal.bias_sigma_nt[a],
            "bias {a}: {} vs {} (sigma {})",
            cal.bias_nt[a],
            truth.bias_nt[a],
            cal.bias_sigma_nt[a]
        );
    }
    // Magnitudes observe the symmetric part S = (M M^T)^(1/2) of the true M.
    let m = Matrix3::from_fn(|r, c| truth.matrix[r][c]);
    let eig = SymmetricEigen::new(m * m.transpose());
    let s_true = eig.eigenvectors
        * Matrix3::from_diagonal(&eig.eigenvalues.map(f64::sqrt))
        * eig.eigenvectors.transpose();
    for r in 0..3 {
        for c in 0..3 {
            assert!(
                (cal.matrix[(r, c)] - s_true[(r, c)]).abs() < MATRIX_TOL,
                "S[{r}][{c}] {} vs {}",
                cal.matrix[(r, c)],
                s_true[(r, c)]
            );
        }
    }
}
