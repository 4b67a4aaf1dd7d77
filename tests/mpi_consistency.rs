//! The same scenes on 1, 2 and 3 ranks give the same nodal A (natural order in fields.h5) to
//! 1e-10 relative: the partition changes, the answer must not.
mod common;
use common::reference::tol;

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn compare_across_ranks(name: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "case.toml", text);
    let tight = ["-magnetic_ksp_rtol", "1e-14"];
    let mut results = Vec::new();
    for ranks in [1usize, 2, 3] {
        let out = dir.path().join(format!("out{ranks}"));
        common::run_ok(ranks, &case, &out, &tight);
        let a = common::read_dataset(&out, "steps/0/A");
        let info = common::run_json(&out);
        assert_eq!(info["ranks"].as_u64(), Some(ranks as u64));
        if ranks > 1 {
            let part = common::read_dataset_i32(&out, "mesh/partition");
            let used: std::collections::BTreeSet<i32> = part.into_iter().collect();
            assert_eq!(used.len(), ranks, "{name}: every rank owns cells");
        }
        results.push(a);
    }
    for (i, r) in results.iter().enumerate().skip(1) {
        let d = max_rel_diff(&results[0], r);
        println!("{name}: max |A_1 - A_{}| / max |A_1| = {d:.2e}", i + 1);
        assert!(
            d < tol("mpi_consistency.nodal_a_across_ranks"),
            "{name}: {} ranks differ from 1 rank by {d:e}",
            i + 1
        );
    }
}

#[test]
fn cylinder_in_uniform_field_is_rank_independent() {
    compare_across_ranks("cylinder", &common::cylinder_case(80));
}

#[test]
fn wire_field_with_particles_is_rank_independent() {
    let text = r#"
[domain]
kind = "rectangle"
x = [-10.0, 10.0]
y = [-10.0, 10.0]
[mesh]
nx = 40
ny = 36
[field]
kind = "wire"
position = [20.0, 0.0]
current = 94.24777960769379
[[particles]]
center = [0.0, 0.0]
radius = 2.0
mu_r = 2.0
[[particles]]
center = [5.1, -3.3]
radius = 1.5
mu_r = 5.0
"#;
    compare_across_ranks("wire", text);
}
