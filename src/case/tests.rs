//! Unit tests of the case file: parsing, defaults, Mason scaling and error keys.
use super::*;

const FULL: &str = r#"
[domain]
kind = "circle"
center = [0.5, 0.5]
radius = 0.5
[mesh]
kind = "regular"
n = 120
[fluid]
viscosity = 1.0
permeability = 1.0
[field]
kind = "rotating"
b0 = 1.0
omega = 1.0
[[particles]]
center = [0.1, 0.5]
radius = 0.025
mu_r = 2.0
[time]
dt = 0.02
t_end = 40.0
[output]
dir = "out/chain"
every = 10
[solver]
magnetic = "-ksp_type cg -pc_type hypre"
"#;

const MINIMAL: &str = "[domain]\nkind = \"rectangle\"\nx = [0.0, 2.0]\ny = [0.0, 1.0]\n\
                       [mesh]\nnx = 40\nny = 20\n[field]\nkind = \"uniform\"\nb0 = [0.0, 1.0]\n";

fn parse(text: &str) -> Result<Case, CaseError> {
    Case::from_str(text, Path::new("cases/test.toml"))
}

/// Parse `text`, expect an error at `key`, check the Display names the file.
fn bad(text: &str, key: &str) -> CaseError {
    let e = match parse(text) {
        Ok(c) => panic!("expected an error at `{key}`, parsed {c:?}"),
        Err(e) => e,
    };
    assert_eq!(e.key, key, "{e}");
    let shown = e.to_string();
    assert!(shown.starts_with("cases/test.toml: `"), "{shown}");
    assert!(shown.contains(". Fix: ") && !e.fix.is_empty(), "{shown}");
    e
}

#[test]
fn full_case_parses_with_values() {
    let c = parse(FULL).expect("valid case");
    let domain = Domain::Circle {
        center: [0.5, 0.5],
        radius: 0.5,
    };
    assert_eq!(c.domain, domain);
    assert_eq!(
        c.mesh,
        MeshSpec {
            kind: MeshKind::Regular,
            n: Some(120),
            nx: None,
            ny: None,
            cut_subdivisions: 4,
            permeability: Default::default(),
        }
    );
    assert_eq!(
        c.fluid,
        Fluid {
            viscosity: 1.0,
            permeability: 1.0
        }
    );
    assert_eq!(
        c.field,
        Field::single(SourceKind::Rotating {
            b0: 1.0,
            omega: 1.0,
            mason: None
        })
    );
    assert_eq!(
        c.particles,
        vec![ParticleSpec {
            center: [0.1, 0.5],
            radius: 0.025,
            mu_r: Some(2.0),
            law: LawKind::Linear,
            chi0: None,
            ms: None,
            force: [0.0, 0.0],
            torque: 0.0,
        }]
    );
    assert_eq!(
        c.time,
        Time {
            dt: 0.02,
            t_end: 40.0
        }
    );
    assert_eq!(
        c.output,
        Output {
            dir: "out/chain".into(),
            every: 10,
            checkpoint_every: 0
        }
    );
    assert_eq!(
        c.solver.magnetic.as_deref(),
        Some("-ksp_type cg -pc_type hypre")
    );
    assert_eq!(c.mesh_counts(), (120, 120));
    assert!((c.element_size() - 1.0 / 120.0).abs() < 1e-15);
}

#[test]
fn defaults_for_optional_sections() {
    let c = parse(MINIMAL).expect("valid case");
    assert_eq!(c.fluid, Fluid::default());
    assert_eq!(
        c.time,
        Time {
            dt: 0.02,
            t_end: 0.0
        }
    );
    assert_eq!(
        c.output,
        Output {
            dir: "out".into(),
            every: 1,
            checkpoint_every: 0
        }
    );
    assert_eq!(c.solver.magnetic, None);
    assert!(c.particles.is_empty());
    assert_eq!(c.mesh_counts(), (40, 20));
    assert_eq!(c.element_size(), 0.05);
    assert_eq!(
        c.field,
        Field::single(SourceKind::Uniform { b0: [0.0, 1.0] })
    );
}

#[test]
fn serde_round_trip() {
    let c = parse(FULL).expect("valid case");
    let json = serde_json::to_string(&c).expect("serialise");
    assert!(json.contains(r#""kind":"circle""#), "{json}");
    let back: Case = serde_json::from_str(&json).expect("deserialise");
    assert_eq!(back, c);
    let toml_text = toml::to_string(&c).expect("toml");
    assert_eq!(parse(&toml_text).expect("re-parse"), c);
}

#[test]
fn unknown_keys_rejected_everywhere() {
    bad(&format!("colour = 1\n{MINIMAL}"), "colour");
    let e = bad(
        &MINIMAL.replace("y = [0.0, 1.0]", "y = [0.0, 1.0]\nz = [0, 1]"),
        "domain.z",
    );
    assert!(e.message.contains("unknown field `z`"), "{e}");
    assert!(e.fix.contains("`x`"), "{e}");
    bad(
        &MINIMAL.replace("b0 = [0.0, 1.0]", "b0 = [0.0, 1.0]\ncolour = 0"),
        "field.colour",
    );
    let p = "[[particles]]\ncenter = [1, 0.5]\nradius = 0.1\nmu_r = 2\n";
    bad(
        &format!("{MINIMAL}{p}{p}radiu = 0.1\n"),
        "particles[1].radiu",
    );
    bad(
        &format!("{MINIMAL}[time]\ndt = 0.1\nsteps = 3\n"),
        "time.steps",
    );
    bad(
        &format!("{MINIMAL}[solver]\nfluid = \"-ksp_type gmres\"\n"),
        "solver.fluid",
    );
}

#[test]
fn missing_section() {
    let e = bad(
        &MINIMAL.replace("[field]\nkind = \"uniform\"\nb0 = [0.0, 1.0]\n", ""),
        "field",
    );
    assert!(e.message.contains("missing"), "{e}");
    bad(
        "[mesh]\nn = 8\n[field]\nkind = \"uniform\"\nb0 = [0, 1]\n",
        "domain",
    );
    bad("", "domain");
}

#[test]
fn wrong_types() {
    let e = bad(&MINIMAL.replace("nx = 40", "nx = \"abc\""), "mesh.nx");
    assert!(e.message.contains("line 6, column 6"), "{e}");
    bad(&FULL.replace("n = 120", "n = \"abc\""), "mesh.n");
    bad(&FULL.replace("n = 120", "n = -4"), "mesh.n");
    bad(&FULL.replace("n = 120", "n = 12.5"), "mesh.n");
    bad(
        &FULL.replace("radius = 0.5", "radius = \"big\""),
        "domain.radius",
    );
    bad(
        &FULL.replace("mu_r = 2.0", "mu_r = [2.0]"),
        "particles[0].mu_r",
    );
    bad(
        &FULL.replace("kind = \"regular\"", "kind = \"adaptive\""),
        "mesh.kind",
    );
    bad(&FULL.replace("every = 10", "every = 10 10"), "output.every");
}

#[test]
fn invalid_values() {
    let e = bad(
        &FULL.replace("radius = 0.025", "radius = -0.025"),
        "particles[0].radius",
    );
    assert!(e.message.contains("> 0"), "{e}");
    bad(&FULL.replace("dt = 0.02", "dt = 0"), "time.dt");
    bad(
        &FULL.replace("viscosity = 1.0", "viscosity = nan"),
        "fluid.viscosity",
    );
    bad(&FULL.replace("omega = 1.0", "omega = inf"), "field.omega");
    bad(
        &FULL.replace("center = [0.1, 0.5]", "center = [nan, 0.5]"),
        "particles[0].center",
    );
    bad(
        &MINIMAL.replace("x = [0.0, 2.0]", "x = [2.0, 0.0]"),
        "domain.x",
    );
    bad(&FULL.replace("every = 10", "every = 0"), "output.every");
}

#[test]
fn wrong_mesh_keys_for_domain_kind() {
    bad(&FULL.replace("n = 120", "nx = 120\nny = 120"), "mesh.nx");
    bad(&MINIMAL.replace("nx = 40", "n = 40"), "mesh.n");
    bad(&MINIMAL.replace("ny = 20\n", ""), "mesh.ny");
    let e = bad(&FULL.replace("n = 120", "n = 122"), "mesh.n");
    assert!(e.message.contains("multiple of 4"), "{e}");
    assert!(e.fix.contains("124"), "{e}");
}

#[test]
fn particle_placement() {
    let p2 = "[[particles]]\ncenter = [0.14, 0.5]\nradius = 0.025\nmu_r = 2.0\n";
    let e = bad(&format!("{FULL}{p2}"), "particles[1].center");
    assert!(e.message.contains("overlaps particle 0"), "{e}");
    let out = FULL.replace("center = [0.1, 0.5]", "center = [0.01, 0.5]");
    let e = bad(&out, "particles[0].center");
    assert!(e.message.contains("not inside the domain"), "{e}");
}

#[test]
fn too_coarse_mesh_suggests_count() {
    // R = 0.5, r = 0.03: n >= 4 R / r = 66.7 -> 67 -> multiple of 4: 68.
    let text = FULL
        .replace("n = 120", "n = 40")
        .replace("radius = 0.025", "radius = 0.03");
    let e = bad(&text, "mesh.n");
    assert!(e.message.contains("particle diameter 0.06"), "{e}");
    assert!(e.message.contains("spans 2.40 elements"), "{e}");
    assert!(e.fix.contains("mesh.n >= 68 "), "{e}");
    assert!(parse(&text.replace("n = 40", "n = 68")).is_ok());
    assert!(parse(&text.replace("n = 40", "n = 64")).is_err());
}

#[test]
fn mason_number_replaces_b0() {
    let text = FULL.replace("b0 = 1.0\nomega = 1.0", "mason = 0.002");
    let c = parse(&text).expect("mason case");
    // |B0| = 1/sqrt(χ Ma) with χ = mu_r - 1 = 1: 1/sqrt(0.002).
    assert!((c.mason_field().unwrap() - 0.002f64.recip().sqrt()).abs() < 1e-12);
    bad(
        &FULL.replace("omega = 1.0", "omega = 1.0\nmason = 0.002"),
        "field.mason",
    );
    bad(
        &text.replace("viscosity = 1.0", "viscosity = 2.0"),
        "fluid.viscosity",
    );
}

#[test]
fn wire_and_fitted() {
    let wire = "kind = \"wire\"\nposition = [0.5, 0.5]\ncurrent = 1.0";
    let text = FULL.replace("kind = \"rotating\"\nb0 = 1.0\nomega = 1.0", wire);
    bad(&text, "field.position");
    let outside = text.replace("position = [0.5, 0.5]", "position = [2.0, 0.5]");
    assert!(parse(&outside).is_ok());
    let fitted = FULL
        .replace("kind = \"regular\"", "kind = \"fitted\"")
        .replace("center = [0.1, 0.5]", "center = [0.5, 0.5]")
        .replace("t_end = 40.0", "t_end = 0.0");
    assert_eq!(
        parse(&fitted).expect("fitted, one particle").mesh.kind,
        MeshKind::Fitted
    );
    let p2 = "[[particles]]\ncenter = [0.6, 0.5]\nradius = 0.025\nmu_r = 2.0\n";
    let e = bad(&format!("{fitted}{p2}"), "mesh.kind");
    assert!(
        e.message.contains("fitted mesh needs exactly one particle"),
        "{e}"
    );
    bad(
        &fitted.replace(
            "center = [0.5, 0.5]\nradius = 0.025",
            "center = [0.4, 0.5]\nradius = 0.025",
        ),
        "particles[0].center",
    );
    bad(&fitted.replace("t_end = 0.0", "t_end = 1.0"), "time.t_end");
    bad(&fitted.replace("n = 120", "n = 10"), "mesh.n");
}

#[test]
fn from_file_names_the_file() {
    let dir = std::env::temp_dir().join(format!("magsim-case-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("c.toml");
    std::fs::write(&file, FULL.replace("dt = 0.02", "dt = -1")).expect("write");
    let e = Case::from_file(&file).expect_err("dt < 0");
    assert_eq!(
        (e.file.as_path(), e.key.as_str()),
        (file.as_path(), "time.dt")
    );
    assert!(e
        .to_string()
        .starts_with(&format!("{}: `time.dt`: ", file.display())));
    std::fs::write(&file, FULL).expect("write");
    assert!(Case::from_file(&file).is_ok());
    let e = Case::from_file(&dir.join("missing.toml")).expect_err("no file");
    assert_eq!(e.key, "(file)");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_inputs_never_panic() {
    let chars: Vec<(usize, char)> = FULL.char_indices().collect();
    for &(i, c) in &chars {
        let removed = format!("{}{}", &FULL[..i], &FULL[i + c.len_utf8()..]);
        let _ = parse(&removed);
        for ins in ["[", "]", "=", "\"", "\u{e9}", "\n", "-", "9e999"] {
            let inserted = format!("{}{ins}{}", &FULL[..i], &FULL[i..]);
            if let Err(e) = parse(&inserted) {
                assert!(!e.key.is_empty() && !e.message.is_empty(), "{e}");
            }
        }
    }
}

#[test]
fn touching_chain_of_2000_validates_quickly() {
    // r = 0.001, centres 2r apart along y = 0.005 in [0, 4] x [0, 0.01]: every particle
    // touches its neighbours, the first and last touch the walls; h = r / 2 exactly.
    let mut text = String::from(
        "[domain]\nkind = \"rectangle\"\nx = [0.0, 4.0]\ny = [0.0, 0.01]\n\
         [mesh]\nnx = 8000\nny = 20\n[field]\nkind = \"uniform\"\nb0 = [1.0, 0.0]\n",
    );
    for k in 0..2000 {
        let x = 0.001 + 0.002 * k as f64;
        text.push_str(&format!(
            "[[particles]]\ncenter = [{x}, 0.005]\nradius = 0.001\nmu_r = 2\n"
        ));
    }
    let start = std::time::Instant::now();
    let case = parse(&text).expect("touching chain is valid");
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
    assert_eq!(case.particles.len(), 2000);
    // Push the last particle slightly into its neighbour.
    let squeezed = text.replace("center = [3.999, 0.005]", "center = [3.9979, 0.005]");
    bad(&squeezed, "particles[1999].center");
}

/// The list form of `[field]`: the minimal case's domain and mesh with `sources` tables.
fn listed(sources: &str) -> String {
    let head = MINIMAL.replace("[field]\nkind = \"uniform\"\nb0 = [0.0, 1.0]\n", "");
    format!("{head}{sources}")
}

#[test]
fn field_sources_as_a_list() {
    let wire = "kind = \"wire\"\nposition = [1.0, -0.5]\ncurrent = 2.0\n";
    let one = parse(&listed(&format!("[field]\n{wire}"))).expect("one-source form");
    let list = parse(&listed(&format!("[[field.sources]]\n{wire}"))).expect("list form");
    assert_eq!(one.field.sources, list.field.sources);
    assert!(list.field.listed && !one.field.listed);
    let text = listed(&format!(
        "[[field.sources]]\n{wire}amplitude = 0.5\nfrequency = 2.0\nwaveform = \"on-off\"\n\
         [[field.sources]]\nkind = \"magnet\"\ncorners = [[-1, -1], [3, -0.5]]\n\
         magnetization = [0, 2]\n[[field.sources]]\nkind = \"uniform\"\nb0 = [0.1, 0]\n"
    ));
    let c = parse(&text).expect("three sources");
    assert_eq!(c.field.sources.len(), 3);
    assert_eq!(
        c.field.sources[1].kind,
        SourceKind::Magnet {
            corners: [[-1.0, -1.0], [3.0, -0.5]],
            magnetization: [0.0, 2.0]
        }
    );
    assert_eq!(c.field.sources[0].time.waveform, Waveform::OnOff);
    // The round trip keeps the form and every source.
    let back = parse(&toml::to_string(&c).expect("toml")).expect("re-parse");
    assert_eq!(back, c);
    let back = parse(&toml::to_string(&one).expect("toml")).expect("re-parse");
    assert_eq!(back, one);
}

#[test]
fn field_source_errors_name_the_source() {
    let wire = "[[field.sources]]\nkind = \"wire\"\nposition = [1.0, -0.5]\ncurrent = 2.0\n";
    let e = bad(
        &listed(&format!(
            "{wire}[[field.sources]]\nkind = \"wire\"\nposition = [1, -1]\n"
        )),
        "field.sources[1].current",
    );
    assert!(e.message.contains("missing"), "{e}");
    bad(
        &listed(&format!("{wire}[[field.sources]]\nkind = \"magnet\"\ncorners = [[0, 0], [1, 1]]\nmagnetization = [0, 1]\n")),
        "field.sources[1].corners",
    );
    bad(
        &listed(&format!(
            "{wire}[[field.sources]]\nkind = \"uniform\"\nb0 = [0, 1]\ncurrent = 1\n"
        )),
        "field.sources[1].current",
    );
    bad(
        &listed(&format!("[field]\nkind = \"uniform\"\nb0 = [0, 1]\n{wire}")),
        "field.kind",
    );
    bad(
        &listed(&format!("{wire}frequency = -1\n")),
        "field.sources[0].frequency",
    );
    bad(
        &listed("[[field.sources]]\nkind = \"rotating\"\nb0 = 1\nomega = 1\nfrequency = 2\n"),
        "field.sources[0].frequency",
    );
    bad(
        &listed(&format!(
            "{wire}[[field.sources]]\nkind = \"rotating\"\nomega = 1\nmason = 0.01\n"
        )),
        "field.sources[1].mason",
    );
}
