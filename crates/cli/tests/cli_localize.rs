//! `localize` on a CARMEN log the test writes itself (a simulated robot in the built-in office):
//! every model tracks it, global localization finds it from nothing, the report has its keys,
//! the trajectory and the plot are written, bad input is refused with one line.

use std::path::Path;
use std::process::Output;

use sensor_models::maps::{Pose2, office, save_map};

mod common;
use common::{assert_bad_input, evo_ape_rmse, json_of, run, simulated_log_along, tmp};

fn simulated_log() -> String {
    simulated_log_along(&common::drive())
}

/// Runs `COMMAND --map MAP --carmen LOG` with more arguments.
fn on_log(command: &str, map: &Path, log: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        command,
        "--map",
        map.to_str().unwrap(),
        "--carmen",
        log.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// Runs `localize --map MAP --carmen LOG` with more arguments.
fn localize(map: &Path, log: &Path, extra: &[&str]) -> Output {
    on_log("localize", map, log, extra)
}

fn setup(name: &str) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    let dir = tmp(name);
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log()).unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    (dir, log, map)
}

/// nav2's max_beams rule: of a 361-beam scan, max_beams 60 scores every 6th beam from beam 0,
/// 61 beams (not 60, and not the 52 of every ceil(361 / 60)-th).
#[test]
fn max_beams_follows_nav2s_rule_on_a_361_beam_log() {
    let dir = tmp("localize_361");
    let log = dir.join("sim361.log");
    std::fs::write(
        &log,
        common::simulated_log_with_beams(&common::drive(), 361),
    )
    .unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    for (max_beams, expected) in [("60", 61), ("2", 2), ("361", 361)] {
        let out = localize(
            &map,
            &log,
            &[
                "--model",
                "likelihood-field",
                "--particles",
                "200",
                "--max-beams",
                max_beams,
                "--json",
            ],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            json_of(&out)["beams_per_scan"],
            expected,
            "max_beams {max_beams}"
        );
    }
}

#[test]
fn every_model_tracks_the_simulated_run() {
    let (dir, log, map) = setup("localize");
    for model in [
        "beam",
        "beam --ray-unknown free",
        "beam --refine",
        "likelihood-field",
        "amcl-prob",
        "amcl-prob --beam-skip",
    ] {
        let trajectory = dir.join(format!("{}.csv", model.replace(' ', "_")));
        let mut words = model.split(' ');
        let model = words.next().unwrap();
        let mut extra = vec![
            "--model",
            model,
            "--particles",
            "300",
            "--seed",
            "3",
            "--trajectory",
            trajectory.to_str().unwrap(),
            "--json",
        ];
        extra.extend(words);
        let v = json_of(&localize(&map, &log, &extra));
        for key in [
            "model",
            "updates",
            "position_rmse_m",
            "position_median_m",
            "heading_rmse_deg",
            "share_within_0_2_m",
            "divergences",
            "ms_per_update",
            "particles_mean",
        ] {
            assert!(v.get(key).is_some(), "{model}: no {key} in {v}");
        }
        // Along the corridor's featureless stretch the drifting odometry is all there is: the
        // error grows there for a few updates (RMSE 0.05-0.21 m); elsewhere it stays at 4 cm.
        let rmse = v["position_rmse_m"].as_f64().unwrap();
        let median = v["position_median_m"].as_f64().unwrap();
        assert!(
            rmse < 0.3 && median < 0.1,
            "{model}: rmse {rmse}, median {median}"
        );
        assert_eq!(v["divergences"], 0, "{model}: {v}");
        assert!(v["updates"].as_u64().unwrap() >= 40, "{v}");
        let csv = std::fs::read_to_string(&trajectory).unwrap();
        assert_eq!(
            csv.lines().count() as u64,
            v["updates"].as_u64().unwrap() + 1,
            "one line per update and a header"
        );
    }
}

#[test]
fn the_plot_is_a_png_or_an_svg_of_the_run() {
    let (dir, log, map) = setup("localize_plot");
    let png = dir.join("run.png");
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--particles",
            "200",
            "--plot",
            png.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(img.width() > 100 && img.height() > 100);
    // The true path (green), the estimate (red) and the clouds (blue) are all drawn.
    let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
    assert!(has([20, 160, 40]) && has([220, 30, 30]) && has([40, 90, 220]));
    // Named .svg: the same picture with the paths and particles as vectors.
    let svg = dir.join("run.svg");
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--particles",
            "200",
            "--plot",
            svg.to_str().unwrap(),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("href=\"data:image/png;base64,"));
    assert_eq!(text.matches("<polyline").count(), 2);
    assert!(text.matches("<circle").count() >= 200);
    // Any other name is refused before the run, and nothing is written.
    let jpg = dir.join("run.jpg");
    let out = localize(
        &map,
        &log,
        &["--model", "amcl", "--plot", jpg.to_str().unwrap()],
    );
    assert_bad_input(&out, "--plot");
    assert!(!jpg.exists());
}

/// The whole corridor west to east (16 m), a quarter turn on the spot, then south through the
/// door into the south-east room: 0.15 m steps, 142 scans, about 70 filter updates.
fn corridor_and_room() -> Vec<Pose2> {
    let mut path: Vec<Pose2> = (0..107)
        .map(|i| Pose2::new(1.5 + 0.15 * i as f64, 7.0, 0.0))
        .collect();
    let end = *path.last().unwrap();
    for i in 1..=10 {
        let theta = -(i as f64) / 10.0 * std::f64::consts::FRAC_PI_2;
        path.push(Pose2::new(end.x, end.y, theta));
    }
    let turned = *path.last().unwrap();
    for i in 1..=25 {
        path.push(Pose2::new(
            turned.x,
            turned.y - 0.15 * i as f64,
            turned.theta,
        ));
    }
    path
}

#[test]
fn global_localization_finds_the_robot_in_the_office() {
    // From nothing: 5000 particles uniform over the office's free cells, ten seeds, nav2's
    // defaults otherwise, with `--anneal auto` (the default: the first updates tempered to keep
    // 5% of the particles effective). Measured (2026-12-15): the likelihood field and AMCL's
    // product converge in 10 of 10 runs within 2-5 updates (median 3), the beam model within
    // 1-53 (median 4); without annealing the beam model converged in 5 of 10, and the others'
    // worst runs took 48 updates, having first settled on the corridor's mirror image (the same
    // walls seen facing west, 1 m to the north). Documented bound: every run of the fields
    // within 10 updates, the beam model's median within 10, also with `--anneal-end converged`
    // (annealing ended once the cloud has converged, as docs/evaluation.md runs the beam model
    // on Intel).
    let dir = tmp("localize_global");
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log_along(&corridor_and_room())).unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    for variant in [
        "likelihood-field",
        "amcl-prob",
        "beam",
        "beam --anneal-end converged",
    ] {
        let mut words = variant.split(' ');
        let model = words.next().unwrap();
        let mut args = vec![
            "--model",
            model,
            "--init",
            "global",
            "--particles",
            "5000",
            "--runs",
            "10",
            "--json",
        ];
        args.extend(words);
        let v = json_of(&localize(&map, &log, &args));
        let g = &v["global"];
        assert_eq!(g["runs"], 10, "{model}: {v}");
        assert_eq!(g["converged_runs"], 10, "{model}: {v}");
        let median = g["median_updates_to_converge"].as_f64().unwrap();
        assert!(median <= 10.0, "{model}: median {median} updates: {v}");
        if model != "beam" {
            let worst = g["updates_to_converge"]
                .as_array()
                .unwrap()
                .iter()
                .map(|u| u.as_u64().unwrap())
                .max()
                .unwrap();
            assert!(worst <= 10, "{model}: a run took {worst} updates: {v}");
        }
    }
}

#[test]
fn bad_input_is_refused_in_one_line() {
    let (dir, log, map) = setup("localize_bad");
    let go = |extra: &[&str]| localize(&map, &log, &[&["--model", "amcl"], extra].concat());
    assert_bad_input(&go(&["--particles", "0"]), "--particles");
    assert_bad_input(&go(&["--init", "1,2"]), "--init");
    assert_bad_input(&go(&["--kld", "100,10"]), "--kld");
    assert_bad_input(&go(&["--anneal", "1.5"]), "--anneal");
    assert_bad_input(
        &localize(&map, &log, &["--model", "beam", "--beam-skip"]),
        "--beam-skip",
    );
    assert_bad_input(&go(&["--alphas", "0.2,-1,0.2,0.2"]), "alpha2");
    assert_bad_input(&go(&["--odometry-drift", "1,0"]), "--odometry-drift");
    assert_bad_input(&go(&["--refine", "0"]), "refine share");
    assert_bad_input(&go(&["--motion-tail", "1.5,5"]), "motion tail share");
    assert_bad_input(&go(&["--motion-tail", "0.1,1"]), "motion tail scale");
    assert_bad_input(&go(&["--motion-tail", "0.1"]), "--motion-tail");
    assert_bad_input(&go(&["--refine", "1,0.5"]), "--refine");
    // Writing the trajectory over the log it reads.
    assert_bad_input(&go(&["--trajectory", log.to_str().unwrap()]), "overwrite");
    // A log that does not lie on the map.
    let far = dir.join("far.log");
    let shifted: String = simulated_log()
        .lines()
        .map(|l| {
            if let Some(rest) = l.strip_prefix("FLASER 180 ") {
                let mut f: Vec<String> = rest.split(' ').map(str::to_string).collect();
                for k in [180, 181, 183, 184] {
                    let v: f64 = f[k].parse().unwrap();
                    f[k] = format!("{}", v + 100.0);
                }
                format!("FLASER 180 {}\n", f.join(" "))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(&far, shifted).unwrap();
    let out = localize(&map, &far, &["--model", "amcl"]);
    assert_bad_input(&out, "off the map");
}

const NAV2_YAML: &str = r#"
bt_navigator:
  ros__parameters:
    use_sim_time: true
amcl:
  ros__parameters:
    alpha1: 0.2
    alpha2: 0.2
    alpha3: 0.2
    alpha4: 0.2
    alpha5: 0.2
    base_frame_id: "base_footprint"
    laser_likelihood_max_dist: 2.0
    laser_model_type: "likelihood_field_prob"
    max_beams: 60
    max_particles: 2000
    min_particles: 500
    pf_err: 0.05
    pf_z: 0.99
    recovery_alpha_fast: 0.0
    recovery_alpha_slow: 0.0
    resample_interval: 1
    robot_model_type: "nav2_amcl::DifferentialMotionModel"
    sigma_hit: 0.2
    update_min_a: 0.2
    update_min_d: 0.25
    z_hit: 0.5
    z_max: 0.05
    z_rand: 0.5
    z_short: 0.05
    frobnicate_rate: 3.0
"#;

#[test]
fn nav2_params_are_read_as_is() {
    let (dir, log, map) = setup("localize_nav2");
    let yaml = dir.join("nav2_params.yaml");
    std::fs::write(&yaml, NAV2_YAML).unwrap();
    let go = |extra: &[&str]| {
        let head = ["--nav2-params", yaml.to_str().unwrap(), "--json"];
        localize(&map, &log, &[&head[..], extra].concat())
    };
    // laser_model_type likelihood_field_prob picks AMCL's product; the unknown key is named.
    let out = go(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    assert_eq!(v["model"], "amcl-prob");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("frobnicate_rate"), "{stderr}");
    assert!(
        !stderr.contains("base_frame_id"),
        "frames are not warned about: {stderr}"
    );
    // The beam model with nav2's weights (sum 1.1): refused unless asked to renormalise.
    assert_bad_input(&go(&["--model", "beam"]), "--renormalize");
    let out = go(&["--model", "beam", "--renormalize", "--particles", "300"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // What the file gets wrong is named.
    std::fs::write(&yaml, NAV2_YAML.replace("pf_z: 0.99", "pf_z: high")).unwrap();
    assert_bad_input(&go(&[]), "pf_z");
    std::fs::write(
        &yaml,
        NAV2_YAML.replace("min_particles: 500", "min_particles: 5000"),
    )
    .unwrap();
    assert_bad_input(&go(&[]), "max_particles");
    // nav2's beam skipping is read and applied to likelihood_field_prob; a bad flag is named.
    std::fs::write(
        &yaml,
        NAV2_YAML.replace(
            "pf_z: 0.99",
            "pf_z: 0.99\n    do_beamskip: true\n    beam_skip_threshold: 0.4",
        ),
    )
    .unwrap();
    let out = go(&["--particles", "300"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("beamskip"), "{stderr}");
    let v = json_of(&out);
    assert!(v["position_rmse_m"].as_f64().unwrap() < 0.3, "{v}");
    std::fs::write(
        &yaml,
        NAV2_YAML.replace("pf_z: 0.99", "pf_z: 0.99\n    do_beamskip: yes please"),
    )
    .unwrap();
    assert_bad_input(&go(&[]), "do_beamskip");
    std::fs::write(&yaml, "amcl: [1, 2\n").unwrap();
    assert_bad_input(&go(&[]), "not YAML");
    std::fs::write(&yaml, "controller_server:\n  ros__parameters: {}\n").unwrap();
    assert_bad_input(&go(&[]), "ros__parameters");
}

#[test]
fn the_corrupted_log_is_written_and_runs_the_same() {
    let (dir, log, map) = setup("localize_write_log");
    let written = dir.join("corrupted.log.gz");
    // nav2's filter: nothing learned, so that the two runs differ only in their input.
    let base = [
        "--nav2",
        "--model",
        "likelihood-field",
        "--particles",
        "300",
        "--seed",
        "4",
        "--json",
    ];
    let first = localize(
        &map,
        &log,
        &[&base[..], &["--write-log", written.to_str().unwrap()]].concat(),
    );
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let a = json_of(&first);
    // The written log carries the corrupted odometry: localize uses it as the log's own.
    let second = localize(&map, &written, &base);
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(
        stderr.contains("the log's own odometry is used"),
        "{stderr}"
    );
    let b = json_of(&second);
    assert_eq!(a["updates"], b["updates"]);
    let (ra, rb) = (
        a["position_rmse_m"].as_f64().unwrap(),
        b["position_rmse_m"].as_f64().unwrap(),
    );
    assert!((ra - rb).abs() < 0.05, "{ra} vs {rb}");
}

#[test]
fn the_likelihood_exponent_is_learned_from_the_even_scans_and_feeds_localize() {
    let (dir, log, map) = setup("localize_exponent");
    let learn = |extra: &[&str]| on_log("likelihood-exponent", &map, &log, extra);
    let scans = common::drive().len().div_ceil(2) as u64;
    let mut exponents = Vec::new();
    for model in ["beam", "likelihood-field", "amcl-prob"] {
        let v = json_of(&learn(&["--model", model, "--json"]));
        assert_eq!(v["model"], model);
        assert_eq!(v["scans"].as_u64(), Some(scans), "{v}");
        assert_eq!(v["beams_per_scan"].as_u64(), Some(60), "{v}");
        let e = v["likelihood_exponent"].as_f64().unwrap();
        assert!(e > 0.0 && e <= 1.0, "{v}");
        assert!(v["unclamped"].as_f64().unwrap() >= e, "{v}");
        let inflation = v["inflation"].as_array().unwrap();
        assert_eq!(inflation.len(), 3);
        assert!(
            inflation.windows(2).all(|w| w[0].as_f64() <= w[1].as_f64()),
            "{v}"
        );
        exponents.push(e);
        // The exponent goes straight into the filter, which still tracks.
        let text = format!("{e}");
        let run = json_of(&localize(
            &map,
            &log,
            &["--model", model, "--likelihood-exponent", &text, "--json"],
        ));
        assert!(run["position_rmse_m"].as_f64().unwrap() < 0.15, "{run}");
    }
    // The JSON itself feeds localize, which reports the exponent it used.
    let written = dir.join("exponent.json");
    std::fs::write(&written, learn(&["--model", "beam", "--json"]).stdout).unwrap();
    let from_file = json_of(&localize(
        &map,
        &log,
        &[
            "--model",
            "beam",
            "--likelihood-exponent",
            written.to_str().unwrap(),
            "--json",
        ],
    ));
    assert_eq!(
        from_file["likelihood_exponent"].as_f64(),
        Some(exponents[0])
    );
    let not_json = dir.join("not.json");
    std::fs::write(&not_json, "{\"exponent\": 0.5}").unwrap();
    assert_bad_input(
        &localize(
            &map,
            &log,
            &[
                "--model",
                "beam",
                "--likelihood-exponent",
                not_json.to_str().unwrap(),
            ],
        ),
        "likelihood_exponent",
    );
    assert_bad_input(
        &localize(
            &map,
            &log,
            &["--model", "beam", "--likelihood-exponent", "0"],
        ),
        "likelihood_exponent",
    );
    // Every scan is all odd or all even: the odd half gives its own, similar estimate.
    let odd = json_of(&learn(&["--model", "beam", "--scans", "odd", "--json"]));
    assert_eq!(
        odd["scans"].as_u64(),
        Some(common::drive().len() as u64 / 2)
    );
    let text = String::from_utf8(learn(&["--model", "beam"]).stdout).unwrap();
    assert!(text.contains("--likelihood-exponent"), "{text}");
    assert_bad_input(
        &learn(&["--model", "beam", "--steps", "0,0.01"]),
        "steps.xy",
    );
    assert_bad_input(&learn(&["--model", "beam", "--steps", "0.05"]), "--steps");
    assert_bad_input(&learn(&[]), "--model");
    // A nav2 YAML chooses the model (likelihood_field_prob) and the beams, as for localize.
    let yaml = dir.join("nav2_params.yaml");
    std::fs::write(&yaml, NAV2_YAML).unwrap();
    let v = json_of(&learn(&["--nav2-params", yaml.to_str().unwrap(), "--json"]));
    assert_eq!(v["model"], "amcl-prob", "{v}");
    assert_eq!(v["beams_per_scan"].as_u64(), Some(60), "{v}");
}

/// [`drive`] as its laser logs it when mounted 0.15 m ahead of the axle (the log still says
/// 0), with turns on the spot at the end of the north leg.
fn laser_ahead_of_the_axle() -> Vec<Pose2> {
    let mut robot = common::drive();
    let end = *robot.last().unwrap();
    for t in [0.4, 0.8, 0.4, 0.0, -0.4, 0.0] {
        robot.push(Pose2::new(end.x, end.y, end.theta + t));
    }
    robot
        .iter()
        .map(|p| *p * Pose2::new(0.15, 0.0, 0.0))
        .collect()
}

#[test]
fn the_laser_offset_is_learned_from_where_the_poses_turn() {
    let (dir, _, map) = setup("localize_offset");
    let log = dir.join("ahead.log");
    std::fs::write(&log, simulated_log_along(&laser_ahead_of_the_axle())).unwrap();
    let base = [
        "--model",
        "likelihood-field",
        "--particles",
        "300",
        "--json",
    ];
    // The log's own mounting (0): used, with a warning that names the estimate.
    let out = localize(&map, &log, &base);
    let v = json_of(&out);
    assert_eq!(v["laser_offset_m"], 0.0);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning") && stderr.contains("0.150 m (+-0.000) ahead of the point"),
        "{stderr}"
    );
    // auto: the laser remounted 0.15 m ahead, the robot's poses the axle's.
    let out = localize(
        &map,
        &log,
        &[&base[..], &["--laser-offset", "auto"]].concat(),
    );
    let v = json_of(&out);
    let offset = v["laser_offset_m"].as_f64().unwrap();
    assert!((offset - 0.15).abs() < 1e-6, "{v}");
    assert_eq!(v["laser_offset_estimate"]["offset_m"], v["laser_offset_m"]);
    assert_eq!(v["divergences"], 0, "{v}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    // A number is taken as given; nonsense is refused.
    let v = json_of(&localize(
        &map,
        &log,
        &[&base[..], &["--laser-offset", "-0.04"]].concat(),
    ));
    assert_eq!(v["laser_offset_m"], -0.04);
    assert_bad_input(
        &localize(
            &map,
            &log,
            &[&base[..], &["--laser-offset", "ahead"]].concat(),
        ),
        "--laser-offset",
    );
}

/// `motion learn` learns from odometry derived with the noise asked for, writes the JSON that
/// `localize --motion-params` reads, and localize reports the alphas it ran with.
#[test]
fn motion_learn_feeds_localize() {
    let (dir, log, map) = setup("motion_learn");
    let out = run(&[
        "motion",
        "learn",
        "--carmen",
        log.to_str().unwrap(),
        "--odometry-noise",
        "0.02,0.01,0.02,0.01",
        "--odometry-drift",
        "1.05,0.95",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    assert_eq!(v["odometry"], "derived");
    assert_eq!(v["alphas"].as_array().unwrap().len(), 4);
    // 82 steps cannot pin the alphas down, but a 5% drift shows.
    let scale = v["scale"][0].as_f64().unwrap();
    assert!((scale - 1.05).abs() < 0.03, "{v}");
    let params = dir.join("motion.json");
    std::fs::write(&params, v.to_string()).unwrap();
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--particles",
            "300",
            "--motion-params",
            params.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json_of(&out);
    assert_eq!(r["alphas"], v["alphas"]);
    assert_eq!(r["odometry_scale_removed"], v["scale"]);
    assert_eq!(r["divergences"], 0, "{r}");
    // A file that is not a motion model is refused with its name.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"alphas": [1, 2]}"#).unwrap();
    let out = localize(
        &map,
        &log,
        &["--model", "amcl", "--motion-params", bad.to_str().unwrap()],
    );
    assert_bad_input(&out, "bad.json");
}

/// `--motion-noise learn`: the filter's alphas learned from the log without its corrected
/// poses, two rounds reported, the last one run; refused beside `--alphas`.
#[test]
fn localize_learns_its_motion_noise_without_ground_truth() {
    let (_dir, log, map) = setup("motion_noise_learn");
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--particles",
            "300",
            "--motion-noise",
            "learn",
            "--json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json_of(&out);
    let rounds = r["motion_noise_learned"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    assert_eq!(r["alphas"], rounds[1]["alphas"]);
    assert_eq!(r["odometry_scale_removed"], rounds[1]["scale"]);
    assert_eq!(r["divergences"], 0, "{r}");
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "amcl",
            "--motion-noise",
            "learn",
            "--alphas",
            "0.1,0.1,0.1,0.1",
        ],
    );
    assert_bad_input(&out, "--alphas");
    assert_bad_input(
        &localize(
            &map,
            &log,
            &["--model", "amcl", "--nav2", "--motion-noise", "learn"],
        ),
        "--motion-noise",
    );
}

/// The defaults learn the motion noise (kept start named, tails on); `--nav2` is nav2's filter;
/// a log too short to learn from falls back to nav2's alphas by default and fails when learning
/// was asked for.
#[test]
fn the_defaults_learn_and_nav2_is_one_flag_away() {
    let (_dir, log, map) = setup("defaults_learn");
    let run = |extra: &[&str]| {
        let out = localize(
            &map,
            &log,
            &[
                &["--model", "likelihood-field", "--particles", "300"],
                extra,
                &["--json"],
            ]
            .concat(),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        json_of(&out)
    };
    let tuned = run(&[]);
    let starts = tuned["motion_noise_starts"].as_array().unwrap();
    assert_eq!(starts.len(), 2);
    assert_eq!(starts.iter().filter(|s| s["kept"] == true).count(), 1);
    assert_eq!(tuned["divergences"], 0, "{tuned}");
    assert_ne!(tuned["alphas"], serde_json::json!([0.2, 0.2, 0.2, 0.2]));
    let nav2 = run(&["--nav2"]);
    assert_eq!(nav2["alphas"], serde_json::json!([0.2, 0.2, 0.2, 0.2]));
    assert!(nav2["motion_noise_learned"].is_null());
    // Every 30th scan: too few updates to fit four alphas and two scales.
    let short = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--particles",
            "300",
            "--every",
            "30",
            "--json",
        ],
    );
    let stderr = String::from_utf8_lossy(&short.stderr);
    assert!(short.status.success(), "{stderr}");
    assert!(stderr.contains("could not be learned"), "{stderr}");
    assert_eq!(
        json_of(&short)["alphas"],
        serde_json::json!([0.2, 0.2, 0.2, 0.2])
    );
    let asked = localize(
        &map,
        &log,
        &[
            "--model",
            "likelihood-field",
            "--every",
            "30",
            "--motion-noise",
            "learn",
        ],
    );
    assert_eq!(asked.status.code(), Some(2));
}

/// `--method auto`: the lookup table on a map where it fits, named in the report.
#[test]
fn the_auto_caster_is_the_table_where_it_fits() {
    let (_dir, log, map) = setup("method_auto");
    let out = localize(
        &map,
        &log,
        &[
            "--model",
            "beam",
            "--method",
            "auto",
            "--particles",
            "200",
            "--json",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(json_of(&out)["method"], "lut");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--method auto: lut"), "{stderr}");
    assert_bad_input(
        &localize(&map, &log, &["--model", "beam", "--method", "fastest"]),
        "--method",
    );
}

/// `log cut`: scans cut out, the odometry continuing across the cut; `localize` runs on the
/// result with the log's own odometry. Bad cuts are refused in one line and write nothing.
#[test]
fn log_cut_makes_a_kidnapped_robot_log_that_localize_runs_on() {
    let (dir, log, map) = setup("log_cut");
    let cut = dir.join("cut.log.gz");
    let go = |extra: &[&str], out: &Path| {
        let mut args = vec!["log", "cut", "--carmen", log.to_str().unwrap()];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        run(&args)
    };
    let out = go(&["--from", "30", "--to", "50", "--json"], &cut);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    let scans = common::drive().len();
    assert_eq!(v["scans_in"], scans);
    assert_eq!(v["scans_out"], scans - 20);
    // Twenty 0.15 m steps of the straight drive cut, and one more into the scan after.
    let jump = v["cuts"][0]["jump_m"].as_f64().unwrap();
    assert!((jump - 21.0 * 0.15).abs() < 1e-3, "{v}");
    assert_eq!(v["cuts"][0]["at"], 30);
    let ran = localize(
        &map,
        &cut,
        &["--model", "likelihood-field", "--nav2", "--json"],
    );
    let stderr = String::from_utf8_lossy(&ran.stderr);
    assert!(ran.status.success(), "{stderr}");
    assert!(
        stderr.contains("the log's own odometry is used"),
        "{stderr}"
    );
    // The filter sees the scans after the cut (its odometry may not update at every one).
    let updates = json_of(&ran)["updates"].as_u64().unwrap();
    assert!(updates > 30 && updates < (scans - 20) as u64, "{updates}");

    let refused = dir.join("refused.log");
    for (extra, needle) in [
        (&["--from", "0", "--to", "5"][..], "--from/--to"),
        (&["--from", "10", "--to", "5"][..], "--from/--to"),
        (&["--from", "10", "--to", "90"][..], "--from/--to"),
        (
            &["--from", "10", "--to", "20", "--from", "15", "--to", "25"][..],
            "--from/--to",
        ),
        (&["--from", "10", "--from", "30", "--to", "20"][..], "--to"),
    ] {
        assert_bad_input(&go(extra, &refused), needle);
        assert!(!refused.exists(), "{extra:?} wrote its output");
    }
    assert_bad_input(&go(&["--from", "10", "--to", "20"], &log), "overwrite");
}

/// Every update's reliability in the trajectory file; `reliability fit` fits it to trajectories
/// with ground truth and reports its separation; a file without the columns is refused.
#[test]
fn trajectories_carry_the_reliability_that_reliability_fit_fits() {
    let (dir, log, map) = setup("reliability_fit");
    let cut = dir.join("cut.log");
    let made = run(&[
        "log",
        "cut",
        "--carmen",
        log.to_str().unwrap(),
        "--from",
        "20",
        "--to",
        "50",
        "--out",
        cut.to_str().unwrap(),
    ]);
    assert!(made.status.success());
    let lost = dir.join("lost.csv");
    let ran = localize(
        &map,
        &cut,
        &[
            "--model",
            "likelihood-field",
            "--nav2",
            "--trajectory",
            lost.to_str().unwrap(),
            "--json",
        ],
    );
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    let text = std::fs::read_to_string(&lost).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (r, e) = (column("reliability"), column("error_m"));
    let rows: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[r].parse().unwrap(), f[e].parse().unwrap())
        })
        .collect();
    assert!(rows.iter().all(|(p, _)| (0.0..=1.0).contains(p)));
    // Tracked before the cut and sure of it; lost after it (nav2's filter does not
    // relocalize) and flagged.
    assert!(
        rows[3..9].iter().all(|(p, e)| *e < 0.5 && *p > 0.5),
        "{rows:?}"
    );
    assert!(rows.iter().any(|(p, e)| *e > 1.0 && *p < 0.5), "{rows:?}");
    let fit = run(&[
        "reliability",
        "fit",
        "--trajectory",
        lost.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        fit.status.success(),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );
    let v = json_of(&fit);
    assert_eq!(v["updates"], rows.len());
    assert!(v["fitted_auc"].as_f64().unwrap() > 0.9, "{v}");
    assert!(v["base_auc"].as_f64().unwrap() > 0.9, "{v}");
    // Recalibrated, the order (and so the AUC) is the base's.
    let (base, again) = (&v["base_auc"], &v["recalibrated_auc"]);
    assert!(
        (base.as_f64().unwrap() - again.as_f64().unwrap()).abs() < 1e-12,
        "{v}"
    );
    for (extra, needle) in [
        (&["--kidnap-prior", "0"][..], "--kidnap-prior"),
        (&["--kidnap-prior", "1.5"][..], "--kidnap-prior"),
        (&["--kidnap-prior", "0.1", "--nav2"][..], "--kidnap-prior"),
        (
            &["--kidnap-prior", "0.1", "--relocalize", "off"][..],
            "--kidnap-prior",
        ),
    ] {
        let mut args = vec!["--model", "likelihood-field"];
        args.extend_from_slice(extra);
        assert_bad_input(&localize(&map, &cut, &args), needle);
    }
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "update,scan,error_m\n0,1,0.1\n").unwrap();
    assert_bad_input(
        &run(&["reliability", "fit", "--trajectory", bad.to_str().unwrap()]),
        "agreement",
    );
    let lost = lost.to_str().unwrap();
    for base in ["1,2,3", "1,2,3,nan", "a,b,c,d"] {
        let args = ["reliability", "fit", "--trajectory", lost, "--base", base];
        assert_bad_input(&run(&args), "--base");
    }
}

/// `evo_ape tum truth est`'s RMSE (no alignment), when `evo_ape` is on PATH.
/// One TUM line: `t x y z qx qy qz qw`.
fn tum_rows(path: &Path) -> Vec<[f64; 8]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            v.try_into().unwrap()
        })
        .collect()
}

/// `--trajectory est.tum` and `--truth-trajectory truth.tum`: the CSV's estimates and truth at
/// the scans' stamps, the heading as a unit quaternion about z; the RMSE between the two files
/// (as `evo_ape tum` computes it, no alignment) is the run's own.
#[test]
fn tum_trajectories_hold_the_run_s_estimates_and_truth() {
    let (dir, log, map) = setup("localize_tum");
    let (csv, est, truth) = (
        dir.join("a.csv"),
        dir.join("est.tum"),
        dir.join("truth.tum"),
    );
    let base = ["--model", "likelihood-field", "--nav2", "--seed", "4"];
    let out = localize(
        &map,
        &log,
        &[&base[..], &["--trajectory", csv.to_str().unwrap()]].concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let extra = [
        "--trajectory",
        est.to_str().unwrap(),
        "--truth-trajectory",
        truth.to_str().unwrap(),
        "--json",
    ];
    let out = localize(&map, &log, &[&base[..], &extra[..]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rmse = json_of(&out)["position_rmse_m"].as_f64().unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(10).map(|x| x.parse().unwrap()).collect())
        .collect();
    let (e, t) = (tum_rows(&est), tum_rows(&truth));
    assert_eq!(e.len(), rows.len());
    assert_eq!(t.len(), rows.len());
    let mut squares = 0.0;
    for ((r, e), t) in rows.iter().zip(&e).zip(&t) {
        for (tum, x, y, theta) in [(e, r[3], r[4], r[5]), (t, r[6], r[7], r[8])] {
            assert!((tum[0] - r[2]).abs() < 1e-6, "stamp {tum:?} {r:?}");
            assert!(
                (tum[1] - x).abs() < 1e-4 && (tum[2] - y).abs() < 1e-4,
                "{tum:?} {r:?}"
            );
            assert_eq!(&tum[3..6], &[0.0, 0.0, 0.0]);
            let norm = tum[6].hypot(tum[7]);
            assert!((norm - 1.0).abs() < 1e-8, "a unit quaternion: {tum:?}");
            let yaw = 2.0 * tum[6].atan2(tum[7]);
            let d = (yaw - theta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(d.abs() < 1e-4, "heading {yaw} against {theta}");
        }
        squares += (e[1] - t[1]).powi(2) + (e[2] - t[2]).powi(2);
    }
    let from_files = (squares / rows.len() as f64).sqrt();
    assert!(
        (from_files - rmse).abs() < 1e-5,
        "{from_files} against {rmse}"
    );
    // And as evo computes it, where evo is installed (`.ci/run` installs it and requires it).
    let required = std::env::var("SENSOR_MODELS_EVO").is_ok_and(|v| v == "required");
    match evo_ape_rmse(&truth, &est) {
        Some(evo) => assert!((evo - rmse).abs() < 1e-3, "evo_ape {evo} against {rmse}"),
        None => assert!(
            !required,
            "SENSOR_MODELS_EVO=required but evo_ape is not on PATH"
        ),
    }
    // Neither may overwrite an input.
    let args = [&base[..], &["--truth-trajectory", log.to_str().unwrap()]].concat();
    assert_bad_input(&localize(&map, &log, &args), "sim.log");
}
