//! Open boundaries (`[flow]`): flows that Q2/Q1 holds exactly, so every check is to round-off.
//! - Poiseuille channel (inflow, outflow, two walls): the parabola, the linear pressure that is
//!   zero at the do-nothing outflow, flux in = flux out, on 1 and 2 ranks;
//! - Couette cell (a moving wall over a wall, open ends): the linear profile, the wall force
//!   η U L / H;
//! - a disk in the channel: on the centreline it stays there and does not turn; next to the
//!   moving wall it turns with the shear, and the two coupled solvers agree;
//! - bad `[flow]` input: exit 2 with the key named.
//!
//! Run: `cargo test --release --test channel`.
mod common;

use std::path::Path;

/// A rectangle [0, 3] x [-0.5, 0.5] on nx x ny cells (no field), `flow` and `extra` appended.
fn channel(nx: usize, ny: usize, flow: &str, extra: &str) -> String {
    format!(
        r#"
[domain]
kind = "rectangle"
x = [0.0, 3.0]
y = [-0.5, 0.5]
[mesh]
nx = {nx}
ny = {ny}
[field]
kind = "uniform"
b0 = [0.0, 0.0]
[fluid]
viscosity = 0.7
[flow]
{flow}
[time]
t_end = 0.0
{extra}
"#
    )
}

const POISEUILLE: &str = r#"left = { kind = "inflow", mean = 1.5 }
right = { kind = "outflow" }"#;

const COUETTE: &str = r#"top = { kind = "moving-wall", velocity = [2.0, 0.0] }
left = { kind = "outflow" }
right = { kind = "outflow" }"#;

/// Run `text` on `ranks` ranks; (nodes, u, p at the nodes, run.json).
fn solve(ranks: usize, text: &str) -> (Vec<[f64; 2]>, Vec<f64>, Vec<f64>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "channel.toml", text);
    let out = dir.path().join("out");
    common::run_ok(ranks, &case, &out, &[]);
    let xy = common::read_dataset(&out, "mesh/nodes");
    let nodes = xy.chunks(2).map(|c| [c[0], c[1]]).collect();
    let u = common::read_dataset(&out, "steps/0/u");
    let p = common::read_dataset(&out, "steps/0/p");
    (nodes, u, p, common::run_json(&out))
}

fn side<'a>(json: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    let sides = json["diagnostics"]["sides"].as_array().expect("sides");
    sides.iter().find(|s| s["side"] == name).expect(name)
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

#[test]
fn poiseuille_channel_is_exact_on_1_and_2_ranks() {
    // Ū = 1.5, H = 1, η = 0.7: u = 6Ū (1/4 - y²), p = 12 η Ū (3 - x) (zero at the outflow).
    for ranks in [1, 2] {
        let (nodes, u, p, json) = solve(ranks, &channel(9, 6, POISEUILLE, ""));
        let (mut du, mut dp) = (0.0f64, 0.0f64);
        for (k, x) in nodes.iter().enumerate() {
            let ue = 9.0 * (0.25 - x[1] * x[1]);
            du = du.max((u[2 * k] - ue).abs()).max(u[2 * k + 1].abs());
            dp = dp.max((p[k] - 12.0 * 0.7 * 1.5 * (3.0 - x[0])).abs());
        }
        assert!(du / 2.25 < 1e-10, "{ranks} ranks: velocity error {du:e}");
        assert!(dp / 37.8 < 1e-10, "{ranks} ranks: pressure error {dp:e}");
        let (q_in, q_out) = (
            num(&side(&json, "left")["flux"]),
            num(&side(&json, "right")["flux"]),
        );
        assert!((q_in + 1.5).abs() < 1e-12, "{ranks} ranks: inflow {q_in}");
        assert!(
            (q_in + q_out).abs() < 1e-12,
            "{ranks} ranks: in {q_in}, out {q_out}"
        );
        assert_eq!(json["diagnostics"]["pressure_pinned"], false);
        // The walls hold the pressure drop: Δp H = 37.8 against the wall shear.
        let fx = num(&side(&json, "bottom")["force"][0]) + num(&side(&json, "top")["force"][0]);
        let fl = num(&side(&json, "left")["force"][0]);
        assert!(
            (fx + fl).abs() < 1e-10 * 37.8,
            "momentum: walls {fx}, inflow {fl}"
        );
    }
}

#[test]
fn couette_cell_is_linear_and_drags_its_walls_with_eta_u_over_h() {
    let (nodes, u, _, json) = solve(1, &channel(6, 4, COUETTE, ""));
    let du = nodes
        .iter()
        .enumerate()
        .map(|(k, x)| {
            (u[2 * k] - 2.0 * (x[1] + 0.5))
                .abs()
                .max(u[2 * k + 1].abs())
        })
        .fold(0.0, f64::max);
    assert!(du / 2.0 < 1e-10, "velocity error {du:e}");
    // η U L / H = 0.7 · 2 · 3 / 1: the fluid holds the moving wall back and drags the other.
    let want = 0.7 * 2.0 * 3.0;
    let top = num(&side(&json, "top")["force"][0]);
    let bottom = num(&side(&json, "bottom")["force"][0]);
    assert!((top + want).abs() < 1e-10 * want, "top wall {top}");
    assert!((bottom - want).abs() < 1e-10 * want, "bottom wall {bottom}");
    // U H / 2 enters on the left and leaves on the right.
    let (q_in, q_out) = (
        num(&side(&json, "left")["flux"]),
        num(&side(&json, "right")["flux"]),
    );
    assert!(
        (q_in + 1.0).abs() < 1e-12 && (q_in + q_out).abs() < 1e-12,
        "{q_in}, {q_out}"
    );
}

const DISK: &str = r#"
[[particles]]
center = [CX, CY]
radius = 0.15
mu_r = 1.0
[solver]
stokes_method = "METHOD"
"#;

/// (U_x, U_y, ω) of the disk at (cx, cy) in `flow` with `method`.
fn disk_velocity(flow: &str, center: [f64; 2], method: &str) -> [f64; 3] {
    let disk = DISK
        .replace("CX", &center[0].to_string())
        .replace("CY", &center[1].to_string())
        .replace("METHOD", method);
    let (_, _, _, json) = solve(1, &channel(60, 20, flow, &disk));
    let p = &json["particles"][0];
    std::array::from_fn(|c| num(&p["velocity"][c]))
}

#[test]
fn a_disk_on_the_centreline_stays_on_it_and_does_not_turn() {
    let w = disk_velocity(POISEUILLE, [1.5, 0.0], "monolithic");
    assert!(
        w[0] > 1.0 && w[0] < 2.25,
        "U_x = {} (mean 1.5, centre 2.25)",
        w[0]
    );
    assert!(w[1].abs() < 1e-10 * w[0], "U_y = {}", w[1]);
    assert!(w[2].abs() < 1e-10 * w[0] / 0.15, "ω = {}", w[2]);
    // Off the centreline it turns with the local shear: above it du/dy = -18y < 0, so it turns
    // anticlockwise, at most at half the vorticity there (1.8; the walls slow it).
    let above = disk_velocity(POISEUILLE, [1.5, 0.2], "monolithic");
    assert!(
        above[2] > 0.5 && above[2] < 1.8,
        "ω = {} above the centreline",
        above[2]
    );
}

#[test]
fn a_disk_by_the_moving_wall_turns_with_the_shear_in_both_solvers() {
    // The ring points' cells touch the moving wall's nodes: the prescribed velocity enters
    // the λ rows (monolithic) and the point velocities (ring-schur).
    let centre = [1.5, 0.5 - 0.15 - 0.05];
    let m = disk_velocity(COUETTE, centre, "monolithic");
    let r = disk_velocity(COUETTE, centre, "ring-schur");
    // du/dy = 2 > 0: the disk turns clockwise, ω ≈ -1.
    assert!(m[2] < -0.5 && m[0] > 1.0, "monolithic {m:?}");
    for c in 0..3 {
        assert!(
            (m[c] - r[c]).abs() < 1e-8 * 2.0,
            "component {c}: {m:?} vs {r:?}"
        );
    }
}

#[test]
fn a_disk_by_the_walls_of_a_uniform_stream_moves_with_it() {
    // Both walls slide at U with open ends: u = U everywhere, and so the disk, even where its
    // ring points' cells hold the walls' prescribed nodes.
    let stream = r#"top = { kind = "moving-wall", velocity = [2.0, 0.0] }
bottom = { kind = "moving-wall", velocity = [2.0, 0.0] }
left = { kind = "outflow" }
right = { kind = "outflow" }"#;
    for method in ["monolithic", "ring-schur"] {
        let w = disk_velocity(stream, [1.5, 0.5 - 0.15 - 0.02], method);
        let err = (w[0] - 2.0).abs().max(w[1].abs()).max(w[2].abs() * 0.15);
        assert!(err < 1e-9, "{method}: {w:?}");
    }
}

/// The square channel of `scripts/verify-channel` with a disk of radius 0.25 at its centre.
fn square_channel(mesh: &str) -> f64 {
    let text = format!(
        r#"
[domain]
kind = "rectangle"
x = [-1.0, 1.0]
y = [-1.0, 1.0]
[mesh]
{mesh}
[field]
kind = "uniform"
b0 = [0.0, 0.0]
[flow]
{POISEUILLE}
[[particles]]
center = [0.0, 0.0]
radius = 0.25
mu_r = 1.0
"#
    );
    let (_, _, _, json) = solve(1, &text);
    let w: [f64; 3] = std::array::from_fn(|c| num(&json["particles"][0]["velocity"][c]));
    assert!(
        w[1].abs() < 1e-12 && w[2].abs() < 1e-12,
        "off the centreline: {w:?}"
    );
    w[0]
}

#[test]
fn a_centreline_disk_converges_to_the_fitted_channel() {
    // The fitted reference (n = 32 is within 3e-8 of n = 128), then 8 and 16 elements per
    // diameter: verify/channel has -0.016 % and -0.0083 % with the default filled particle
    // (the paper's ring: -0.167 % and -0.087 %).
    let fitted = square_channel("kind = \"fitted\"\nn = 32");
    let e8 = square_channel("nx = 32\nny = 32") / fitted - 1.0;
    let e16 = square_channel("nx = 64\nny = 64") / fitted - 1.0;
    assert!(
        e16.abs() < 5e-4 && e8.abs() < 5e-4,
        "errors {e8:e}, {e16:e}"
    );
    assert!(e16.abs() < e8.abs(), "no convergence: {e8:e}, {e16:e}");
}

#[test]
fn a_bead_passing_close_to_the_wire_is_captured_and_a_far_one_leaves() {
    // The capture scene of cases/capture-wire.toml, shortened: one listed bead low in the
    // channel and one injected high (band of one height), at the same time.
    let text = r#"
[domain]
kind = "rectangle"
x = [0.0, 3.0]
y = [0.0, 1.0]
[mesh]
nx = 75
ny = 25
[field]
kind = "wire"
position = [1.0, -0.2]
current = 60.0
[flow]
left = { kind = "inflow", mean = 0.5 }
right = { kind = "outflow" }
[[particles]]
center = [0.2, 0.2]
radius = 0.08
mu_r = 3.0
[injection]
times = [0.0]
band = [0.85, 0.85]
radius = 0.08
mu_r = 3.0
[capture]
hold_time = 0.4
[time]
dt = 0.025
t_end = 6.0
[output]
every = 1000
"#;
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "capture.toml", text);
    let out = dir.path().join("out");
    common::run_ok(2, &case, &out, &[]);
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let of = |id: &str| -> Vec<String> {
        let rows = events
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>());
        rows.filter(|f| f[2] == id)
            .map(|f| f[3].to_string())
            .collect()
    };
    assert_eq!(of("0"), ["captured"], "the low bead:\n{events}");
    assert_eq!(of("1"), ["entered", "left"], "the high bead:\n{events}");
    let json = common::run_json(&out);
    assert_eq!(json["population"]["captured"], 1);
    // The list changed twice (an entry, an exit) and the system was set up again each time,
    // but the fluid's pivot order was computed once.
    assert_eq!(json["fluid_orderings"], 1, "{json}");
    // Captured by the wire: on the bottom wall within a few radii of x = 1.
    let row = events.lines().find(|l| l.contains("captured")).unwrap();
    let f: Vec<f64> = row.split(',').filter_map(|v| v.parse().ok()).collect();
    let (x, y) = (f[f.len() - 2], f[f.len() - 1]);
    assert!(
        (x - 1.0).abs() < 0.5 && y < 0.08 + 0.05,
        "captured at ({x}, {y})"
    );
}

#[test]
fn particles_coming_and_going_agree_on_1_2_and_3_ranks() {
    // Entries every 0.125, exits after about 1: the layout changes at most steps.
    let text = r#"
[domain]
kind = "rectangle"
x = [0.0, 1.2]
y = [-0.5, 0.5]
[mesh]
nx = 24
ny = 20
[field]
kind = "uniform"
b0 = [0.3, 0.0]
[flow]
left = { kind = "inflow", mean = 1.0 }
right = { kind = "outflow" }
[injection]
rate = 8.0
band = [-0.3, 0.3]
radius = 0.1
mu_r = 2.0
seed = 11
[time]
dt = 0.025
t_end = 1.5
[output]
every = 100
"#;
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "ranks.toml", text);
    let run = |ranks: usize| {
        let out = dir.path().join(format!("out{ranks}"));
        common::run_ok(ranks, &case, &out, &[]);
        let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
        (read("events.csv"), read("particles.csv"))
    };
    let fields = |l: &str| l.split(',').map(String::from).collect::<Vec<_>>();
    let (events1, rows1) = run(1);
    let left = events1.lines().filter(|l| l.contains(",left,")).count();
    assert!(left >= 3, "exits: {left}\n{events1}");
    for ranks in [2, 3] {
        let (events, rows) = run(ranks);
        // Same events (step, id, kind) and positions to round-off.
        for (a, b) in events1.lines().zip(events.lines()).skip(1) {
            let (a, b) = (fields(a), fields(b));
            assert_eq!(a[..4], b[..4], "{ranks} ranks: event");
            for c in 4..6 {
                let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
                assert!(
                    (x - y).abs() < 1e-9,
                    "{ranks} ranks: event position {x} vs {y}"
                );
            }
        }
        assert_eq!(
            events1.lines().count(),
            events.lines().count(),
            "{ranks} ranks"
        );
        assert_eq!(
            rows1.lines().count(),
            rows.lines().count(),
            "{ranks} ranks: rows"
        );
        for (a, b) in rows1.lines().zip(rows.lines()).skip(1) {
            let (a, b) = (fields(a), fields(b));
            assert_eq!(a[..3], b[..3], "{ranks} ranks: row keys");
            for c in 3..9 {
                let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
                assert!(
                    (x - y).abs() < 1e-8,
                    "{ranks} ranks: column {c}: {x} vs {y}"
                );
            }
        }
    }
}

fn assert_rejected(text: &str, key: &str) {
    let dir = tempfile::tempdir().unwrap();
    let case = common::write_case(dir.path(), "bad.toml", text);
    let out = dir.path().join("out");
    let o = common::run_case(1, &case, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{key}: {err}");
    assert!(
        err.contains(key) && err.contains("bad.toml"),
        "{key}: {err}"
    );
    assert!(!Path::new(&out).exists(), "{key}: output left behind");
}

#[test]
fn bad_flow_input_names_the_key() {
    let both = r#"left = { kind = "inflow", mean = 1.0 }
right = { kind = "inflow", mean = 1.0 }"#;
    assert_rejected(&channel(9, 6, both, ""), "flow.left.kind");
    let normal = r#"top = { kind = "moving-wall", velocity = [1.0, 0.5] }"#;
    assert_rejected(&channel(9, 6, normal, ""), "flow.top.velocity");
    let backwards = r#"left = { kind = "inflow", mean = -1.0 }
right = { kind = "outflow" }"#;
    assert_rejected(&channel(9, 6, backwards, ""), "flow.left.mean");
    let foreign = r#"right = { kind = "outflow", mean = 1.0 }"#;
    assert_rejected(&channel(9, 6, foreign, ""), "flow.right.mean");
    let injection = |keys: &str| format!("[injection]\nrate = 1.0\nmu_r = 2.0\n{keys}");
    let band = injection("band = [-0.45, 0.0]\nradius = 0.1");
    assert_rejected(&channel(60, 20, POISEUILLE, &band), "injection.band");
    let wide = injection("band = [0.0, 0.0]\nradius = 0.6");
    assert_rejected(&channel(9, 6, POISEUILLE, &wide), "injection.radius");
    let closed = injection("band = [0.0, 0.0]\nradius = 0.1");
    assert_rejected(&channel(60, 20, COUETTE, &closed), "injection");
    // Periodic sides are not implemented: the kind is unknown.
    let periodic = r#"left = { kind = "periodic" }"#;
    assert_rejected(
        &channel(9, 6, periodic, ""),
        "`flow.left`: unknown variant `periodic`",
    );
    let unknown = r#"front = { kind = "wall" }"#;
    assert_rejected(&channel(9, 6, unknown, ""), "front");
    let circle = r#"
[domain]
kind = "circle"
center = [0.0, 0.0]
radius = 1.0
[mesh]
n = 16
[field]
kind = "uniform"
b0 = [1.0, 0.0]
[flow]
left = { kind = "outflow" }
"#;
    assert_rejected(circle, "flow.left");
}
