//! `magsim::plot`: pictures of a synthetic run directory written in the solver's layout, the
//! error paths (each names its file), and, on request, the pictures of a real run:
//!
//! ```sh
//! MAGSIM_PLOT_RUN=out/wire-single cargo test --release --test plot -- --ignored
//! ```
//! writes them into `$MAGSIM_PLOT_RUN/plots` (or `$MAGSIM_PLOT_DIR`).
use std::path::{Path, PathBuf};

use magsim::plot::{plot_run, PlotError, PlotOptions};

const CASE: &str = r#"
[domain]
kind = "rectangle"
x = [0.0, 2.0]
y = [0.0, 1.0]
[mesh]
nx = 40
ny = 20
[field]
kind = "rotating"
b0 = 1.0
omega = 1.0
[[particles]]
center = [0.5, 0.5]
radius = 0.15
mu_r = 2.0
[[particles]]
center = [1.5, 0.5]
radius = 0.15
mu_r = 2.0
[time]
dt = 0.1
t_end = 0.2
"#;

const HEADER: &str = "step,t,id,x,y,theta,u,v,omega,fx,fy,torque\n";

/// The solver's own structured nx × ny Q9 mesh of [x0, x1] × [y0, y1], cells as i64.
fn q9_mesh(nx: usize, ny: usize, x: [f64; 2], y: [f64; 2]) -> (Vec<[f64; 2]>, Vec<[i64; 9]>) {
    let m = magsim::mesh::rectangle(x, y, nx, ny);
    let cells = m.cells.iter().map(|c| c.map(|n| n as i64)).collect();
    (m.nodes, cells)
}

fn write_2d(group: &hdf5::Group, name: &str, rows: &[[f64; 2]]) {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let ds = group
        .new_dataset::<f64>()
        .shape([rows.len(), 2])
        .create(name)
        .unwrap();
    ds.write_raw(&flat).unwrap();
}

/// `fields.h5` as the solver writes it: the mesh, then steps 0 and 2 (output every 2 steps)
/// with B = (1 + x, y) and, when `flow`, a vortex u = (-(y - 0.5), x - 1).
fn write_fields(path: &Path, flow: bool, cells_override: Option<Vec<[i64; 9]>>) {
    let (nodes, cells) = q9_mesh(16, 8, [0.0, 2.0], [0.0, 1.0]);
    let cells = cells_override.unwrap_or(cells);
    let file = hdf5::File::create(path).unwrap();
    let mesh = file.create_group("mesh").unwrap();
    write_2d(&mesh, "nodes", &nodes);
    let flat: Vec<i64> = cells.iter().flatten().copied().collect();
    let ds = mesh
        .new_dataset::<i64>()
        .shape([cells.len(), 9])
        .create("cells")
        .unwrap();
    ds.write_raw(&flat).unwrap();
    let part = vec![0i32; cells.len()];
    mesh.new_dataset::<i32>()
        .shape([cells.len()])
        .create("partition")
        .unwrap()
        .write_raw(&part)
        .unwrap();
    let steps = file.create_group("steps").unwrap();
    for (k, t) in [(0usize, 0.0f64), (2, 0.2)] {
        let g = steps.create_group(&k.to_string()).unwrap();
        g.new_attr::<f64>()
            .create("time")
            .unwrap()
            .write_scalar(&t)
            .unwrap();
        let a: Vec<f64> = nodes.iter().map(|p| p[0] * p[1]).collect();
        g.new_dataset::<f64>()
            .shape([nodes.len()])
            .create("A")
            .unwrap()
            .write_raw(&a)
            .unwrap();
        let b: Vec<[f64; 2]> = nodes.iter().map(|p| [1.0 + p[0], p[1]]).collect();
        write_2d(&g, "B", &b);
        if flow {
            let u: Vec<[f64; 2]> = nodes.iter().map(|p| [-(p[1] - 0.5), p[0] - 1.0]).collect();
            write_2d(&g, "u", &u);
        }
    }
}

/// A run directory: case.toml, particles.csv (steps 0..=2) and, optionally, fields.h5.
fn run_dir(fields: bool, flow: bool) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("case.toml"), CASE).unwrap();
    let mut csv = HEADER.to_string();
    for k in 0..3 {
        let t = 0.1 * k as f64;
        for (id, x0) in [(0, 0.5), (1, 1.5)] {
            let x = x0 + if id == 0 { 0.05 } else { -0.05 } * k as f64;
            csv.push_str(&format!(
                "{k},{t},{id},{x},0.5,{},0,0,0,0,0,0\n",
                0.3 * k as f64
            ));
        }
    }
    std::fs::write(dir.path().join("particles.csv"), csv).unwrap();
    if fields {
        write_fields(&dir.path().join("fields.h5"), flow, None);
    }
    dir
}

fn names(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

/// A PNG of at least `min_bytes` (a blank 800 × 800 picture compresses to about 3 kB).
fn assert_png(path: &Path, min_bytes: usize) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert!(
        bytes.len() >= min_bytes,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
}

#[test]
fn a_run_with_flow_gives_every_picture() {
    let run = run_dir(true, true);
    let plots = run.path().join("plots/nested");
    let files = plot_run(run.path(), &plots, &PlotOptions::default()).unwrap();
    assert_eq!(
        names(&files),
        [
            "trajectories.png",
            "particles-step0.png",
            "field-B-step0.png",
            "field-speed-step0.png",
            "particles-step2.png",
            "field-B-step2.png",
            "field-speed-step2.png",
        ]
    );
    for f in &files {
        assert!(f.starts_with(&plots));
        let colour_map = !f.ends_with("trajectories.png");
        assert_png(f, if colour_map { 20_000 } else { 8_000 });
    }
}

#[test]
fn times_pick_the_nearest_output_step_and_magnetostatics_has_no_speed() {
    let run = run_dir(true, false);
    let plots = run.path().join("plots");
    let opts = PlotOptions {
        times: Some(vec![0.19]),
    };
    let files = plot_run(run.path(), &plots, &opts).unwrap();
    assert_eq!(
        names(&files),
        [
            "trajectories.png",
            "particles-step2.png",
            "field-B-step2.png"
        ]
    );
}

#[test]
fn without_fields_the_particle_steps_are_used() {
    let run = run_dir(false, false);
    let opts = PlotOptions {
        times: Some(vec![0.1]),
    };
    let files = plot_run(run.path(), &run.path().join("plots"), &opts).unwrap();
    assert_eq!(names(&files), ["trajectories.png", "particles-step1.png"]);
    assert_png(&files[1], 4_000);
}

#[test]
fn a_magnetostatics_only_run_without_particle_table_plots_its_fields() {
    let run = run_dir(true, false);
    std::fs::remove_file(run.path().join("particles.csv")).unwrap();
    let files = plot_run(
        run.path(),
        &run.path().join("plots"),
        &PlotOptions::default(),
    )
    .unwrap();
    assert_eq!(
        names(&files),
        [
            "trajectories.png",
            "particles-step0.png",
            "field-B-step0.png",
            "particles-step2.png",
            "field-B-step2.png"
        ]
    );
    assert_png(&files[2], 20_000);
}

fn error_of(run: &Path) -> String {
    let e: PlotError = plot_run(run, &run.join("plots"), &PlotOptions::default()).unwrap_err();
    e.to_string()
}

#[test]
fn bad_directories_and_files_are_named() {
    let e = error_of(Path::new("/nonexistent/run"));
    assert!(e.contains("/nonexistent/run"), "{e}");

    let run = run_dir(false, false);
    std::fs::write(run.path().join("particles.csv"), "step,t,x\n0,0,1\n").unwrap();
    let e = error_of(run.path());
    assert!(
        e.contains("particles.csv: line 1") && e.contains("header"),
        "{e}"
    );

    let run = run_dir(false, false);
    std::fs::remove_file(run.path().join("case.toml")).unwrap();
    let e = error_of(run.path());
    assert!(e.contains("no case found"), "{e}");

    let run = run_dir(false, false);
    let mut cells = q9_mesh(16, 8, [0.0, 2.0], [0.0, 1.0]).1;
    cells[3][4] = 1_000_000;
    write_fields(&run.path().join("fields.h5"), true, Some(cells));
    let e = error_of(run.path());
    assert!(
        e.contains("fields.h5") && e.contains("mesh/cells") && e.contains("cell 3"),
        "{e}"
    );

    let run = run_dir(false, false);
    std::fs::write(run.path().join("fields.h5"), "not HDF5").unwrap();
    let e = error_of(run.path());
    assert!(e.contains("fields.h5"), "{e}");
}

#[test]
#[ignore = "needs a real run: MAGSIM_PLOT_RUN=DIR"]
fn plots_a_real_run() {
    let run = PathBuf::from(std::env::var("MAGSIM_PLOT_RUN").expect("set MAGSIM_PLOT_RUN=DIR"));
    let plots = std::env::var("MAGSIM_PLOT_DIR").map_or(run.join("plots"), PathBuf::from);
    let start = std::time::Instant::now();
    let files = plot_run(&run, &plots, &PlotOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    for f in &files {
        println!("{}", f.display());
    }
    println!(
        "{} pictures in {:.2} s",
        files.len(),
        start.elapsed().as_secs_f64()
    );
}
