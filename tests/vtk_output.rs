//! ParaView output: the VTK files are read back — by the VTK library itself
//! (Python `vtk`) when it is available, always by a plain parser here — and
//! their dimensions, array names and values checked against the run.
//! Set BIOFILM_REQUIRE_VTK=1 (as .ci/run does) to make the VTK-library check
//! mandatory; BIOFILM_VTK_PYTHON names the interpreter (default python3).
mod common;
use std::path::Path;
use std::process::Command;

fn run(out: &Path) {
    let st = common::bin()
        .args([
            "run",
            "fig5-chemotaxis-both-walls",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--steps",
            "200",
            "--set",
            "domain.nx=64",
            "--set",
            "domain.ny=32",
            "--set",
            "output.vtk_interval_s=1.25e-4",
        ])
        .status()
        .unwrap();
    assert!(st.success());
}

/// The numbers of the DataArray called `name` in an ASCII VTK XML file.
fn array(text: &str, name: &str) -> Vec<f64> {
    let start = text
        .find(&format!("Name=\"{name}\""))
        .unwrap_or_else(|| panic!("array {name} missing"));
    let body = &text[start..];
    let open = body.find('>').unwrap() + 1;
    let close = body.find("</DataArray>").unwrap();
    body[open..close]
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect()
}

#[test]
fn vtk_files_match_the_run() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    run(&out);
    let vtk = out.join("vtk");
    let pvd = std::fs::read_to_string(vtk.join("fields.pvd")).unwrap();
    assert_eq!(
        pvd.matches("<DataSet").count(),
        3,
        "frames at steps 0, 100, 200"
    );
    let vti = std::fs::read_to_string(vtk.join("fields_000000200.vti")).unwrap();
    assert!(
        vti.contains("WholeExtent=\"0 63 0 31 0 0\"") && vti.contains("Spacing=\"1.25 1.25 1\"")
    );
    let vel = array(&vti, "velocity_um_s");
    assert_eq!(vel.len(), 64 * 32 * 3);
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint.json")).unwrap())
            .unwrap();
    let u: Vec<f64> = ck["state"]["u"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let c: Vec<f64> = ck["state"]["c"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for k in 0..u.len() {
        assert!(
            (vel[3 * k] - u[k] * 1e4).abs() <= 1e-8 * (1.0 + (u[k] * 1e4).abs()),
            "velocity at node {k}"
        );
    }
    let sub = array(&vti, "substrate");
    assert!(sub
        .iter()
        .zip(&c)
        .all(|(a, b)| (a - b).abs() <= 1e-8 * (1.0 + b.abs())));
    assert_eq!(array(&vti, "pressure_dyn_cm2").len(), 64 * 32);
    let vtp = std::fs::read_to_string(vtk.join("structures_000000200.vtp")).unwrap();
    let kind = array(&vtp, "kind");
    assert_eq!(kind.iter().filter(|&&k| k == 0.0).count(), 2, "two walls");
    assert_eq!(kind.iter().filter(|&&k| k == 1.0).count(), 7, "seven cells");
    assert!(kind.contains(&2.0), "links drawn");

    // The VTK library itself.
    let python = std::env::var("BIOFILM_VTK_PYTHON").unwrap_or_else(|_| "python3".into());
    let required = std::env::var("BIOFILM_REQUIRE_VTK").is_ok_and(|v| v == "1");
    let have = Command::new(&python)
        .args(["-c", "import vtk"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            !required,
            "BIOFILM_REQUIRE_VTK=1 but `{python} -c 'import vtk'` fails"
        );
        eprintln!("SKIPPED the VTK-library check: the Python `vtk` package is not installed (set BIOFILM_VTK_PYTHON)");
        return;
    }
    let script = format!(
        r#"
import vtk
r = vtk.vtkXMLImageDataReader(); r.SetFileName(r"{vti}"); r.Update()
img = r.GetOutput()
print("dims", *img.GetDimensions())
pd = img.GetPointData()
print("arrays", *sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())))
v = pd.GetArray("velocity_um_s")
print("u0", repr(v.GetTuple3(0)[0]))
print("umax", repr(max(abs(v.GetTuple3(i)[0]) for i in range(v.GetNumberOfTuples()))))
p = vtk.vtkXMLPolyDataReader(); p.SetFileName(r"{vtp}"); p.Update()
poly = p.GetOutput()
print("lines", poly.GetNumberOfLines(), "points", poly.GetNumberOfPoints())
"#,
        vti = vtk.join("fields_000000200.vti").display(),
        vtp = vtk.join("structures_000000200.vtp").display()
    );
    let o = Command::new(&python)
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "vtk read failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    let get = |key: &str| {
        text.lines()
            .find(|l| l.starts_with(key))
            .unwrap()
            .to_string()
    };
    assert_eq!(get("dims"), "dims 64 32 1");
    assert_eq!(
        get("arrays"),
        "arrays channel_region pressure_dyn_cm2 substrate velocity_um_s"
    );
    let u0: f64 = get("u0")
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!((u0 - u[0] * 1e4).abs() <= 1e-8 * (1.0 + u0.abs()));
    let umax: f64 = get("umax")
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let want = u.iter().fold(0.0f64, |a, b| a.max(b.abs())) * 1e4;
    assert!((umax - want).abs() <= 1e-8 * want);
    let line = get("lines");
    let lines: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(
        lines[1].parse::<usize>().unwrap(),
        kind.len(),
        "as many VTK lines as walls + rings + links"
    );
}

#[test]
fn render_redraws_frames_and_writes_an_animation() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    run(&out);
    let st = common::bin()
        .args(["render", out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    for step in [0, 100, 200] {
        let name = biofilm_ib::run::output::frame_file_name(step, 1.25e-6);
        let f = std::fs::File::open(out.join("frames").join(name)).unwrap();
        let dec = png::Decoder::new(f);
        let reader = dec.read_info().unwrap();
        let info = reader.info();
        // 80 × 40 µm at 10 px/µm, axes around it, the colour bar beside
        assert_eq!(
            (info.width, info.height),
            (62 + 800 + 16 + 120, 44 + 400 + 50)
        );
    }
    let g = std::fs::File::open(out.join("animation.gif")).unwrap();
    let mut dec = gif::DecodeOptions::new().read_info(g).unwrap();
    let mut n = 0;
    while dec.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, 3, "one GIF frame per ParaView frame");
    assert!(out.join("diagnostics.png").exists());
}

#[test]
fn render_rejects_corrupted_files_without_panicking() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    run(&out);
    // truncate the last velocity array of one frame
    let f = out.join("vtk").join("fields_000000100.vti");
    let text = std::fs::read_to_string(&f).unwrap();
    std::fs::write(&f, &text[..text.len() / 3]).unwrap();
    let o = common::bin()
        .args(["render", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cannot render") && !err.contains("panicked"),
        "{err}"
    );
}
