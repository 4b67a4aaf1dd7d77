//! A permeable cylinder (mu_r = 2, a = 1) at the centre of a circular domain (R = 20) in a
//! uniform field: the exact interior field is uniform,
//! B_in = 2 mu_r B0 / ((mu_r + 1) + (mu_r - 1)(a/R)²). On the regular (unfitted) mesh the mean
//! B inside the particle must converge to it: errors decrease and are < 1% on the finest mesh.
mod common;
use common::reference::tol;

#[test]
fn mean_field_inside_a_permeable_cylinder_converges() {
    let dir = tempfile::tempdir().unwrap();
    let (mu_r, a, r) = (2.0f64, 1.0f64, 20.0f64);
    let exact = 2.0 * mu_r / ((mu_r + 1.0) + (mu_r - 1.0) * (a / r).powi(2));
    let mut errors = Vec::new();
    for n in [80usize, 160, 320] {
        let case = common::write_case(dir.path(), &format!("c{n}.toml"), &common::cylinder_case(n));
        let out = dir.path().join(format!("out{n}"));
        common::run_ok(2, &case, &out, &[]);
        let info = common::run_json(&out);
        let b = &info["particles"][0]["mean_b"];
        let (bx, by) = (b[0].as_f64().unwrap(), b[1].as_f64().unwrap());
        let err = (bx - exact).abs() / exact;
        println!("n = {n:4} ({} elements per diameter): mean Bx = {bx:.6}, exact {exact:.6}, relative error {err:.3e}", n / 20);
        assert!(
            by.abs() < tol("cylinder.symmetry"),
            "By should vanish by symmetry, got {by}"
        );
        errors.push(err);
    }
    assert!(
        errors.windows(2).all(|w| w[1] < w[0]),
        "errors not decreasing: {errors:?}"
    );
    assert!(
        errors[2] < tol("cylinder.finest_error"),
        "finest-mesh error {} ≥ 1%",
        errors[2]
    );
}
