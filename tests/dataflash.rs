//! ArduPilot DataFlash logs: the reader against a flight the tests write (binary and text),
//! its conversion into a conventions.md flight log, the real ArduCopter text excerpt, the
//! servo map's `field`, `mavid convert` and `mavid log-info` without a map.

mod common;

use common::dataflash::{self as w, SERVO_MAP};
use common::{repo, run_mavid as mavid, stderr_of};
use mavid::ingest::{
    density, list_log, load_log, load_log_detailed, DataFlash, LoadOptions, LogKind, LogSpec,
};
use std::path::{Path, PathBuf};

/// The written flight as `name` (binary unless it ends in .log) and its servo map, in `dir`.
fn write_flight(dir: &Path, name: &str) -> (PathBuf, PathBuf) {
    let log = dir.join(name);
    if name.ends_with(".log") {
        std::fs::write(&log, w::text()).unwrap();
    } else {
        std::fs::write(&log, w::binary()).unwrap();
    }
    let map = dir.join("servo.toml");
    std::fs::write(&map, SERVO_MAP).unwrap();
    (log, map)
}

/// The reader on the written flight, binary and text: every message, its instance, record
/// count, time base, values and the units FMTU gives.
///
/// Checked by hand against pymavlink 2.4.50 (`mavutil.mavlink_connection(path)`,
/// `recv_match(type=...)`) on the binary file this writer makes: the message names and
/// record counts (IMU 401, ATT 201, ARSP 72, BARO 81, GPS 21, XKF1 101, RCOU 201), TimeUS of
/// the first and last record of each, and field values: IMU GyrX/AccZ (f32), ATT Roll, Pitch,
/// Yaw (centidegrees ×0.01 applied by both), GPS Lat, Lng (degE7 ×1e-7 by both) and Alt
/// (×0.01 by both), BARO Alt, Press and Temp (×0.01), RCOU C1..C4 agree to the last digit
/// (the figures asserted below are pymavlink's); on the text file likewise, to the digits
/// written. pymavlink needs the GPS week and milliseconds (GWk, GMS) to set its clock. GPS Spd (`i`
/// with FMTU multiplier 1e-2) is 1726 in pymavlink, which leaves FMTU multipliers to its
/// caller, and 17.26 m/s here, which applies them.
#[test]
fn the_reader_gives_the_written_values() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["f.bin", "f.log"] {
        let (log, _) = write_flight(dir.path(), name);
        let df = DataFlash::read(&log).unwrap();
        assert_eq!(df.text, name.ends_with(".log"));
        assert!(df.warnings.is_empty(), "{name}: {:?}", df.warnings);
        let count = |m: &str| df.topic(m, 0).map_or(0, |t| t.len());
        let counts: Vec<usize> = ["IMU", "ATT", "ARSP", "BARO", "GPS", "XKF1", "RCOU"]
            .iter()
            .map(|m| count(m))
            .collect();
        // 4 s at 100, 50, 20 (less the 0.5 s gap's 9 records), 20, 5, 25, 50 Hz.
        assert_eq!(counts, [401, 201, 72, 81, 21, 101, 201], "{name}");
        let imu = df.topic("IMU", 0).unwrap();
        assert_eq!(imu.timestamp[0], w::T0_US);
        assert_eq!(imu.timestamp[400], w::T0_US + 4_000_000);
        let t = 1.37;
        let k = 37;
        assert!((imu.field("GyrX").unwrap()[k] - w::gyro(t)[0]).abs() < 1e-6);
        assert!((imu.field("AccZ").unwrap()[k] - w::acc(t)[2]).abs() < 1e-5);
        let att = df.topic("ATT", 0).unwrap();
        let k = 20; // t = 1.4 s
        assert!((att.field("Roll").unwrap()[k] - w::roll_deg(1.4)).abs() < 0.005 + 1e-9);
        assert!((att.field("Yaw").unwrap()[k] - w::yaw_deg(1.4)).abs() < 0.005 + 1e-9);
        let gps = df.topic("GPS", 0).unwrap();
        let (lat, lon, alt, spd) = w::gps(2.0);
        assert!((gps.field("Lat").unwrap()[5] - lat).abs() < 1e-7);
        assert!((gps.field("Lng").unwrap()[5] - lon).abs() < 1e-7);
        assert!((gps.field("Alt").unwrap()[5] - alt).abs() < 0.005 + 1e-9);
        assert!((gps.field("Spd").unwrap()[5] - spd).abs() < 1e-9, "{name}");
        assert_eq!(df.topic("BARO", 0).unwrap().field("Temp").unwrap()[3], 20.0);
        assert_eq!(df.topic("RCOU", 0).unwrap().field("C3").unwrap()[7], 1600.0);
        // The values pymavlink gives for these records (doc comment).
        let at = |m: &str, f: &str, k: usize| df.topic(m, 0).unwrap().field(f).unwrap()[k];
        assert_eq!(at("ATT", "Roll", 20), 8.09);
        assert_eq!(at("ATT", "Pitch", 20), 4.38);
        assert_eq!(at("ATT", "Yaw", 20), 358.0);
        assert!((at("GPS", "Lat", 5) - 47.39772).abs() < 1e-12);
        assert!((at("GPS", "Lng", 5) - 8.54564).abs() < 1e-12);
        assert_eq!(at("GPS", "Alt", 5), 484.0);
        assert_eq!(at("RCOU", "C1", 7), 1415.0);
        assert_eq!(at("RCOU", "C4", 7), 1478.0);
        assert!((at("BARO", "Alt", 3) - 52.3).abs() < 1e-6);
        assert!((at("IMU", "GyrX", 37) - -0.18355092406272888).abs() < 1e-8);
        let unit = |m: &str, f: &str| {
            df.formats[m]
                .fields
                .iter()
                .find(|x| x.name == f)
                .and_then(|x| x.unit.clone())
        };
        assert_eq!(unit("IMU", "GyrX").as_deref(), Some("rad/s"), "{name}");
        assert_eq!(unit("BARO", "Press").as_deref(), Some("Pa"));
        assert_eq!(unit("RCOU", "C1").as_deref(), Some("us"));
    }
}

/// The conversion: one 100 Hz time base over the span the required messages share, each
/// message interpolated from its own time base (servo outputs held), the airspeed gap NaN,
/// attitude in rad with yaw across north, density from pressure and temperature, the
/// vane-less layout (no alpha, beta; vn, ve, vd).
#[test]
fn a_dataflash_log_becomes_a_flight_log() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["f.bin", "f.log"] {
        let (log, map) = write_flight(dir.path(), name);
        let spec = LogSpec::parse(&format!("{}:{}", log.display(), map.display()));
        let l = load_log_detailed(&spec, &LoadOptions::default()).unwrap();
        assert_eq!(l.kind, LogKind::Dataflash);
        let f = &l.log;
        assert_eq!(f.len(), 401, "{name}");
        assert!((f.t()[0] - 1.0).abs() < 1e-12);
        assert!(!f.has_air_angles());
        let col = |c: &str| f.table.get(c).unwrap();
        for (k, &t) in f.t().iter().enumerate() {
            let g = w::gyro(t);
            assert!((col("p")[k] - g[0]).abs() < 1e-6, "{name} t {t}");
            assert!((col("r")[k] - g[2]).abs() < 1e-6);
            assert!((col("az")[k] - w::acc(t)[2]).abs() < 1e-5);
            // ATT at 50 Hz: interpolation error and centidegree storage < 0.01 deg.
            assert!((col("phi")[k].to_degrees() - w::roll_deg(t)).abs() < 0.01);
            assert!((col("theta")[k].to_degrees() - w::pitch_deg(t)).abs() < 0.01);
            let psi = col("psi")[k].to_degrees();
            let yaw = w::yaw_deg(t);
            let d = (psi - yaw).rem_euclid(360.0);
            assert!(d.min(360.0 - d) < 0.01, "{name} t {t}: psi {psi} yaw {yaw}");
            assert!(psi > -180.0 && psi <= 180.0);
            assert!((col("vn")[k] - 17.0).abs() < 1e-6);
            assert!((col("d")[k] - w::ekf(t)[5]).abs() < 1e-4);
            let (alt, p, c) = w::baro(t);
            assert!((col("h")[k] - alt).abs() < 1e-4);
            assert!((col("rho")[k] - density(p, c)).abs() < 1e-6);
            assert!((col("lat")[k] - w::gps(t).0).abs() < 1e-7);
            // Outputs held from the 50 Hz record at or before t.
            let held = ((t - 1.0) * 50.0 + 1e-6).floor() / 50.0 + 1.0;
            let pw = w::pwm(held);
            let de_l = (-20.0 + (pw[0] as f64 - 1000.0) * 0.04).to_radians();
            assert!((col("de_l")[k] - de_l).abs() < 1e-12, "{name} t {t}");
            assert!((col("dr")[k] - (-0.3 + (pw[3] as f64 - 1000.0) * 0.0006)).abs() < 1e-12);
            assert!((col("thr")[k] - 0.6).abs() < 1e-12);
            let v = col("V")[k];
            let in_gap = t > w::ARSP_GAP.0 + 1e-9 && t < w::ARSP_GAP.1 - 1e-9;
            if in_gap {
                assert!(v.is_nan(), "{name} t {t}: {v}");
            } else {
                // ARSP at 20 Hz: interpolation error of 18 + sin t below 0.05^2 / 8 m/s.
                assert!((v - w::airspeed(t)).abs() < 3.2e-4, "{name} t {t}: {v}");
            }
        }
        let nan = col("V").iter().filter(|x| x.is_nan()).count();
        assert_eq!(nan, 49);
        assert!(
            f.warnings.iter().any(|x| x.contains("ARSP 0: 1 gap(s)")),
            "{:?}",
            f.warnings
        );
        assert!(f
            .warnings
            .iter()
            .any(|x| x.contains("vn, ve, vd from XKF1")));
    }
}

/// The real ArduCopter 3.1 text excerpt (old format: TimeMS, FMT of FMT with four labels):
/// listed, and refused as a flight log naming what it lacks.
#[test]
fn the_arducopter_excerpt_is_listed_and_refused_for_what_it_lacks() {
    let p = repo("tests/data/dataflash/ardupilot_LogAnalyzer_nan_log_excerpt.log");
    let l = list_log(&p).unwrap().unwrap();
    assert_eq!(l.format, LogKind::Dataflash);
    let find = |n: &str| l.topics.iter().find(|t| t.name == n).unwrap();
    assert_eq!(find("IMU").messages, 8);
    assert_eq!(find("ATT").messages, 2);
    // ATT by its TimeMS, GPS by its boot time T (its TimeMS is the GPS time of week).
    assert!((find("ATT").t_start.unwrap() - 95.891).abs() < 1e-9);
    assert!((find("GPS").t_start.unwrap() - 95.901).abs() < 1e-9);
    assert_eq!(find("PARM").messages, 3);
    assert_eq!(find("RCOU").fields.len(), 9);
    assert_eq!(l.params, 3);
    let e = load_log(
        &LogSpec::parse(p.to_str().unwrap()),
        &LoadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("cannot make a flight log, missing"), "{e}");
    assert!(
        e.contains("message ARSP (Airspeed), and XKF1 or NKF1"),
        "{e}"
    );
    assert!(e.contains("no servo map given"), "{e}");
    let o = mavid(&[
        "identify",
        repo("models/avcaaf.toml").to_str().unwrap(),
        "--log",
        p.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr_of(&o).contains("message ARSP (Airspeed)"),
        "{}",
        stderr_of(&o)
    );
    let o = mavid(&["log-info", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "dataflash");
    let names: Vec<&str> = v["topics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    for m in ["ATT", "IMU", "IMU2", "GPS", "RCOU", "CTUN", "MODE"] {
        assert!(names.contains(&m), "{names:?}");
    }
}

/// A servo map names a DataFlash output by `field`, a ULog one by `channel`: the wrong one is
/// refused naming the surface and the key.
#[test]
fn servo_maps_name_fields_for_dataflash_and_channels_for_ulog() {
    let dir = tempfile::tempdir().unwrap();
    let (log, _) = write_flight(dir.path(), "f.bin");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, SERVO_MAP.replacen("field = \"C1\"", "channel = 0", 1)).unwrap();
    let spec = LogSpec::parse(&format!("{}:{}", log.display(), bad.display()));
    let e = load_log(&spec, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("channel \"de_l\", field \"channel\""), "{e}");
    assert!(
        e.contains("a DataFlash servo map gives field = \"C1\""),
        "{e}"
    );
    let ulg = repo("tests/data/ulog/pyulog_sample_log_small.ulg");
    let m = dir.path().join("servo.toml");
    let spec = LogSpec::parse(&format!("{}:{}", ulg.display(), m.display()));
    let e = load_log(&spec, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("a ULog servo map gives channel = N"), "{e}");
    let both = dir.path().join("both.toml");
    std::fs::write(
        &both,
        SERVO_MAP.replacen("field = \"C1\"", "field = \"C1\"\nchannel = 0", 1),
    )
    .unwrap();
    let spec = LogSpec::parse(&format!("{}:{}", log.display(), both.display()));
    let e = load_log(&spec, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("one of them"), "{e}");
}

/// `mavid convert` writes the log as mapped; the CSV read back gives the same channels (NaN
/// where the log has gaps); an existing output is refused without --force.
#[test]
fn convert_round_trips_a_dataflash_log() {
    let dir = tempfile::tempdir().unwrap();
    let (log, map) = write_flight(dir.path(), "f.bin");
    let spec = format!("{}:{}", log.display(), map.display());
    let out = dir.path().join("f.csv");
    let o = mavid(&["convert", &spec, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let direct = load_log(&LogSpec::parse(&spec), &LoadOptions::default()).unwrap();
    let back = load_log(
        &LogSpec::parse(out.to_str().unwrap()),
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(back.table.names(), direct.table.names());
    assert!(!back.table.names().iter().any(|n| n == "alpha"));
    for n in direct.table.names() {
        let (a, b) = (direct.table.get(n).unwrap(), back.table.get(n).unwrap());
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(1.0),
                "{n}: {x} vs {y}"
            );
        }
    }
    // With its map, log-info reads the log as a flight log.
    let o = mavid(&["log-info", &spec, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "dataflash");
    assert_eq!(v["rows"], 401);
    assert_eq!(v["channels"]["V"]["nan"], 49);
    let o = mavid(&["convert", &spec, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr_of(&o).contains("f.csv"), "{}", stderr_of(&o));
    let o = mavid(&["convert", &spec, "--out", out.to_str().unwrap(), "--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
}

/// `mavid log-info` on a ULog without a servo map lists its topics, fields, rates and spans.
#[test]
fn log_info_lists_a_ulog_without_a_map() {
    let p = repo("tests/data/ulog/pyulog_sample_log_small.ulg");
    let o = mavid(&["log-info", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "ulog");
    assert_eq!(v["params"], 980);
    let topics = v["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 72);
    let t = topics
        .iter()
        .find(|t| t["name"] == "airspeed" && t["instance"] == 0)
        .unwrap();
    assert_eq!(t["messages"], 595);
    assert!((t["rate_hz"].as_f64().unwrap() - 91.34).abs() < 0.01);
    assert!((t["t_start"].as_f64().unwrap() - 20.3192).abs() < 1e-3);
    let fields: Vec<&str> = t["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert!(fields.contains(&"true_airspeed_m_s"), "{fields:?}");
    let o = mavid(&["log-info", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("ulog log, 72 topic(s)"), "{text}");
    assert!(
        text.contains("airspeed 0: timestamp, indicated_airspeed_m_s"),
        "{text}"
    );
}
