//! Log ingest on the real sample files in tests/data: the column map for
//! the ETH data-driven-dynamics CSV, the PX4 ULog reader, segments and log lists.

mod common;

use common::{flight, gzip_bytes, repo, run_mavid as mavid, SAMPLE_SERVO_MAP};
use mavid::ingest::read_mapped_csv;

#[test]
fn ethz_fixedwing_csv_through_its_column_map() {
    let csv = repo("tests/data/flight_csv/ethz_ddd_fixedwing_model.csv.gz");
    let map = repo("flight_logs/maps/ethz_ddd_fixedwing_model.toml");
    let log = read_mapped_csv(&csv, &map).unwrap();
    assert_eq!(log.len(), 2000);
    let c = |n: &str| log.col(n);
    // Time base as in the file: 30.00 .. 89.97 s in 0.03 s steps.
    assert_eq!(c("t")[0], 30.0);
    assert!((c("t")[1999] - 89.97).abs() < 1e-9);
    // Row 0: |(7.53605, 0, 0.39025)| = 7.5462 m/s; q = (0.98206, 0, 0.18856, 0) is
    // theta = 2 asin(0.18856) = 21.737 deg; alpha = theta - flight-path angle
    // = 21.737 + atan(0.39025 / 7.53605) = 24.70 deg; wings level, heading north.
    assert!((c("V")[0] - 7.5462).abs() < 1e-3, "V0 = {}", c("V")[0]);
    assert!((c("theta")[0].to_degrees() - 21.737).abs() < 1e-2);
    assert!((c("alpha")[0].to_degrees() - 24.70).abs() < 1e-2);
    assert_eq!(c("phi")[0], 0.0);
    assert_eq!(c("psi")[0], 0.0);
    assert_eq!(c("beta")[0], 0.0);
    // Accelerometer: az = -9.11 (about -g cos theta), ax = +3.63 (g sin theta).
    assert!(c("az")[0] < -8.0 && (c("az")[0] + 9.80665 * c("theta")[0].cos()).abs() < 0.01);
    assert!((c("ax")[0] - 9.80665 * c("theta")[0].sin()).abs() < 0.01);
    // Elevator command +1 (nose up) is trailing edge up: de = -0.53 rad on both sides.
    assert!((c("de_l")[0] + 0.53).abs() < 1e-12 && (c("de_r")[0] + 0.53).abs() < 1e-12);
    // ... and -0.29935 at the end: +0.1587 rad.
    assert!((c("de_l")[1999] - 0.53 * 0.29935).abs() < 1e-4);
    assert!(c("thr").iter().all(|&x| x == 0.0));
    // The dive at the end: 44 m/s down, pitch -65 deg, alpha small (-1.9 deg); V = 49.81 m/s.
    let last = 1999;
    assert!(c("theta")[last].to_degrees() < -60.0);
    assert!(
        c("alpha")[last].to_degrees().abs() < 3.0,
        "alpha end {}",
        c("alpha")[last].to_degrees()
    );
    assert!((c("V")[last] - (22.54f64.hypot(44.42))).abs() < 0.05);
    // No NaN, no gaps; the still-air assumption is stated.
    assert!(
        log.warnings.iter().any(|w| w.contains("still air")),
        "{:?}",
        log.warnings
    );
    assert!(
        !log.warnings
            .iter()
            .any(|w| w.contains("NaN") || w.contains("gap")),
        "{:?}",
        log.warnings
    );
    for name in mavid::ingest::REQUIRED_COLUMNS {
        assert!(c(name).iter().all(|x| x.is_finite()), "{name}");
    }
}

const ULG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/ulog/pyulog_sample_log_small.ulg"
);

#[test]
fn pyulog_sample_topics_counts_and_parameters() {
    use mavid::ingest::ulog::{ULog, Value};
    let u = ULog::read(std::path::Path::new(ULG)).unwrap();
    assert_eq!(u.version, 1);
    assert_eq!(u.topic_names().len(), 56);
    let n = |name: &str| u.topic(name, 0).unwrap().len();
    assert_eq!(n("airspeed"), 595);
    assert_eq!(n("airspeed_validated"), 8);
    assert_eq!(n("vehicle_angular_velocity"), 1812);
    assert_eq!(n("vehicle_attitude"), 1298);
    assert_eq!(u.param("MAV_TYPE"), Some(22.0));
    assert_eq!(u.param("SYS_AUTOSTART"), Some(13014.0));
    assert_eq!(u.param("FW_AIRSPD_TRIM"), Some(23.0));
    assert_eq!(
        u.info.get("ver_hw"),
        Some(&Value::Str("CUBEPILOT_CUBEORANGE".into()))
    );
    assert!(u.warnings.is_empty(), "{:?}", u.warnings);
    // Attitude quaternions are unit quaternions (float32 in the log).
    let att = u.topic("vehicle_attitude", 0).unwrap();
    let q: Vec<&[f64]> = (0..4)
        .map(|i| att.field(&format!("q[{i}]")).unwrap())
        .collect();
    for k in 0..att.len() {
        let norm = q.iter().map(|c| c[k] * c[k]).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "row {k}: |q| = {norm}");
    }
    // Timestamps increase within a topic; on the ground, armed: accelerometer z near -g.
    assert!(att.timestamp.windows(2).all(|w| w[1] > w[0]));
    let sc = u.topic("sensor_combined", 0).unwrap();
    let az = sc.field("accelerometer_m_s2[2]").unwrap();
    assert!(az.iter().all(|&a| (-9.9..-9.4).contains(&a)));
    // The ground-test airspeed is slightly negative, as the README says.
    let tas = u
        .topic("airspeed", 0)
        .unwrap()
        .field("true_airspeed_m_s")
        .unwrap();
    assert!(tas.iter().all(|&v| (-4.0..0.0).contains(&v)));
}

fn sample_map(dir: &tempfile::TempDir) -> std::path::PathBuf {
    let p = dir.path().join("servo.toml");
    std::fs::write(&p, SAMPLE_SERVO_MAP).unwrap();
    p
}

#[test]
fn pyulog_sample_as_a_flight_log() {
    use mavid::ingest::quat_to_euler;
    use mavid::ingest::ulog::ULog;
    use mavid::ingest::{read_ulog, ulog_flight_log, ServoMap, UlogOptions};
    use mavid::numerics::interp::interp;
    let dir = tempfile::tempdir().unwrap();
    let map = sample_map(&dir);
    let path = std::path::Path::new(ULG);
    let u = ULog::read(path).unwrap();
    let r = read_ulog(path, Some(&map), &UlogOptions::default()).unwrap();
    let log = &r.log;
    assert_eq!(r.rate, 100.0);
    // Time base: from the latest first sample of the used topics (actuator_outputs 1 at
    // 20.329151 s) in 0.01 s steps to the earliest last sample: 640 rows.
    let aux = u.topic("actuator_outputs", 1).unwrap();
    let t = log.t();
    assert_eq!(t[0], aux.timestamp[0] as f64 * 1e-6);
    assert_eq!(log.len(), 640);
    for (k, &tk) in t.iter().enumerate() {
        assert!((tk - (t[0] + k as f64 * 0.01)).abs() < 1e-9);
    }
    let end = |name: &str| *u.topic(name, 0).unwrap().timestamp.last().unwrap() as f64 * 1e-6;
    assert!(
        t[639] <= end("vehicle_attitude") && t[639] <= *aux.timestamp.last().unwrap() as f64 * 1e-6
    );
    // Every topic has a 0.16 s hole after its first sample: vehicle_attitude from 20.3267
    // to 20.4880 s (rows 0-15 NaN), vehicle_angular_velocity to 20.4909 s (rows 0-16):
    // not interpolated across, and reported.
    let phi = log.col("phi");
    assert!(phi[..16].iter().all(|x| x.is_nan()));
    assert!(phi[16..].iter().all(|x| x.is_finite()));
    let p = log.col("p");
    assert!(p[..17].iter().all(|x| x.is_nan()));
    assert!(p[17..].iter().all(|x| x.is_finite()));
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("vehicle_attitude 0: 1 gap(s)")),
        "{:?}",
        log.warnings
    );
    assert!(
        log.warnings
            .iter()
            .any(|w| w.contains("17 row(s) with missing or NaN")),
        "{:?}",
        log.warnings
    );
    let att = r
        .topics
        .iter()
        .find(|t| t.topic == "vehicle_attitude")
        .unwrap();
    assert_eq!(att.messages, 1298);
    assert!((att.rate_hz - 199.66).abs() < 0.01, "{}", att.rate_hz);
    assert_eq!(att.gaps.len(), 1);
    assert!((att.gaps[0].1 - 0.1613).abs() < 1e-3);
    // Values pass through unaltered: p is the linear interpolation of xyz[0], V of the
    // (denser) airspeed topic, the attitude that of the quaternion.
    let av = u.topic("vehicle_angular_velocity", 0).unwrap();
    let tav = av.t();
    let tas = u.topic("airspeed", 0).unwrap();
    let ttas = tas.t();
    let va = u.topic("vehicle_attitude", 0).unwrap();
    let tva = va.t();
    for k in [17, 100, 333, 639] {
        let p = interp(&tav, av.field("xyz[0]").unwrap(), t[k]);
        assert!((log.col("p")[k] - p).abs() < 1e-12, "row {k}");
        let v = interp(&ttas, tas.field("true_airspeed_m_s").unwrap(), t[k]);
        assert!((log.col("V")[k] - v).abs() < 1e-12, "row {k}");
        let q: Vec<f64> = (0..4)
            .map(|i| interp(&tva, va.field(&format!("q[{i}]")).unwrap(), t[k]))
            .collect();
        let (f, th, ps) = quat_to_euler([q[0], q[1], q[2], q[3]]);
        assert!(
            (phi[k] - f).abs() < 1e-12
                && (log.col("theta")[k] - th).abs() < 1e-12
                && (log.col("psi")[k] - ps).abs() < 1e-12
        );
    }
    // On the ground: V slightly negative (-3.6 .. -1.1 m/s), level within 2 deg, az ~ -g.
    assert!(log.col("V")[17..].iter().all(|v| (-3.7..-1.1).contains(v)));
    assert!(phi[17..].iter().all(|f| f.abs() < 2f64.to_radians()));
    assert!(log.col("az")[17..].iter().all(|a| (-9.8..-9.4).contains(a)));
    // Controls: AUX1 held at 1000 (-> thr 0), AUX2-4 at 1500 (mid-range -> 0 rad).
    for c in ["thr", "de_l", "de_r", "dr"] {
        assert!(log.col(c).iter().all(|&x| x == 0.0), "{c}");
    }
    // Air data and position are optional columns, present here.
    let rho = log.table.get("rho").unwrap();
    assert!(
        rho.iter().all(|&r| (1.1916..1.1918).contains(&r)),
        "{:?}",
        &rho[..3]
    );
    assert!(log.table.get("h").unwrap()[17..]
        .iter()
        .all(|&h| (85.7..86.4).contains(&h)));
    assert!(log.table.has("n") && log.table.has("vn"));
    // alpha/beta are not logged: left to the air-data reconstruction, and said so; the map's
    // wind = "none" derives them under still air instead.
    assert!(!log.has_air_angles() && !log.table.has("u"));
    assert!(log
        .warnings
        .iter()
        .any(|w| w.contains("alpha, beta left to the air-data reconstruction")));
    let still = dir.path().join("still.toml");
    std::fs::write(&still, format!("wind = \"none\"\n{SAMPLE_SERVO_MAP}")).unwrap();
    let derived = read_ulog(path, Some(&still), &UlogOptions::default())
        .unwrap()
        .log;
    assert!(derived.has_air_angles() && derived.table.has("u"));
    assert!(derived
        .warnings
        .iter()
        .any(|w| w.contains("alpha, beta derived") && w.contains("still air")));
    for c in ["u", "v", "alpha", "beta"] {
        assert!(
            derived.table.get(c).unwrap().iter().all(|x| x.is_nan()),
            "{c}"
        );
    }
    // Every row then has a NaN in a required column (alpha, beta), not only the first 17.
    assert!(derived
        .warnings
        .iter()
        .any(|w| w.contains("640 row(s) with missing or NaN")));
    // ... but on the ground without GPS the EKF flags its horizontal position and velocity
    // invalid (xy_valid = v_xy_valid = false in all 636 messages): those are not used, so
    // n, e, vn, ve (and the derived alpha, beta above) are NaN in every row; the vertical
    // ones are valid and used.
    for w in [
        "vx, vy flagged invalid (v_xy_valid = false) in 636 of 636",
        "x, y flagged invalid (xy_valid = false) in 636 of 636",
    ] {
        assert!(
            log.warnings.iter().any(|x| x.contains(w)),
            "{w}: {:?}",
            log.warnings
        );
    }
    for c in ["n", "e", "vn", "ve"] {
        assert!(log.table.get(c).unwrap().iter().all(|x| x.is_nan()), "{c}");
    }
    let lp = u.topic("vehicle_local_position", 0).unwrap();
    let d = interp(&lp.t(), lp.field("z").unwrap(), t[200]);
    assert!((log.table.get("d").unwrap()[200] - d).abs() < 1e-12);

    // A different rate changes the time base only.
    let opts = UlogOptions {
        rate: Some(50.0),
        gap: None,
    };
    let r50 = read_ulog(path, Some(&map), &opts).unwrap();
    assert_eq!(r50.log.len(), 320);
    assert_eq!(r50.log.t()[0], t[0]);

    // Missing pieces are named, each with the file.
    let e = read_ulog(path, None, &UlogOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pyulog_sample_log_small.ulg")
            && e.contains("de_l, de_r, dr, thr")
            && e.contains("servo map"),
        "{e}"
    );
    let mut no_att = u.clone();
    no_att
        .topics
        .retain(|t| t.name != "vehicle_attitude" && t.name != "airspeed");
    no_att.topics.retain(|t| t.name != "airspeed_validated");
    let m = ServoMap::read(&map).unwrap();
    let e = ulog_flight_log(&no_att, Some(&m), &UlogOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pyulog_sample_log_small.ulg")
            && e.contains("phi, theta, psi: topic vehicle_attitude"),
        "{e}"
    );
    let bad = ServoMap::from_str(
        &SAMPLE_SERVO_MAP.replace("channel = 3", "channel = 20"),
        &map,
    )
    .unwrap();
    let e = ulog_flight_log(&u, Some(&bad), &UlogOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("dr: field output[20] not in topic actuator_outputs instance 1"),
        "{e}"
    );
    let e = ServoMap::from_str(&SAMPLE_SERVO_MAP.replace("deg = [-25, 25]\n", ""), &map)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("servo.toml") && e.contains("\"de_l\"") && e.contains("\"rad\""),
        "{e}"
    );
}

#[test]
fn segments_cut_by_time_and_report_afresh() {
    use mavid::ingest::{load_log, load_logs, LoadOptions, LogSpec};
    let csv = repo("tests/data/flight_csv/ethz_ddd_fixedwing_model.csv.gz");
    let map = repo("flight_logs/maps/ethz_ddd_fixedwing_model.toml");
    let log = read_mapped_csv(&csv, &map).unwrap();
    // 40 <= t <= 50 with t = 30 + 0.03 k: k = 334 .. 666 (40.02 .. 49.98 s), 333 rows.
    let seg = log.segment(40.0, 50.0).unwrap();
    assert_eq!(seg.len(), 333);
    assert!((seg.t()[0] - 40.02).abs() < 1e-9 && (seg.t()[332] - 49.98).abs() < 1e-9);
    assert_eq!(seg.col("theta")[0], log.col("theta")[334]);
    // The still-air note survives; the segment is stated.
    assert!(seg.warnings.iter().any(|w| w.contains("still air")));
    assert!(seg
        .warnings
        .iter()
        .any(|w| w.contains("segment t = 40.02 .. 49.98 s (333 of 2000 rows")));
    // Open ends and exact sample times are inclusive.
    assert_eq!(log.segment(f64::NEG_INFINITY, 30.0).unwrap().len(), 1);
    assert_eq!(log.segment(89.97, f64::INFINITY).unwrap().len(), 1);
    // Errors: reversed, outside, empty; each names the file.
    let e = |a: f64, b: f64| log.segment(a, b).unwrap_err().to_string();
    assert!(e(50.0, 40.0).contains("from must be <= to"));
    let m = e(100.0, 110.0);
    assert!(
        m.contains("outside the log")
            && m.contains("30 .. 89.97")
            && m.contains("ethz_ddd_fixedwing_model.csv"),
        "{m}"
    );
    assert!(e(40.001, 40.002).contains("holds no sample"));

    // A NaN row outside the segment is not reported for it.
    let names: Vec<String> = log.table.names().to_vec();
    let mut cols: Vec<Vec<f64>> = names
        .iter()
        .map(|n| log.table.get(n).unwrap().to_vec())
        .collect();
    let vi = names.iter().position(|n| n == "V").unwrap();
    cols[vi][10] = f64::NAN;
    let table = mavid::ingest::Table::from_columns(&log.table.path, names, cols).unwrap();
    let holed = mavid::ingest::FlightLog::from_table(table).unwrap();
    assert!(holed
        .warnings
        .iter()
        .any(|w| w.contains("1 row(s) with missing or NaN")));
    let seg = holed.segment(40.0, 50.0).unwrap();
    assert!(
        !seg.warnings.iter().any(|w| w.contains("NaN")),
        "{:?}",
        seg.warnings
    );
    let seg = holed.segment(30.0, 31.0).unwrap();
    assert!(
        seg.warnings
            .iter()
            .any(|w| w
                .contains("1 row(s) with missing or NaN values in required columns (lines 12)")),
        "{:?}",
        seg.warnings
    );

    // Several logs: a conventions CSV, the mapped CSV (path:map), the .ulg with --map.
    let clean = flight("clean.csv.gz");
    let specs = vec![
        LogSpec::parse(clean.to_str().unwrap()),
        LogSpec::parse(&format!("{}:{}", csv.display(), map.display())),
    ];
    let logs = load_logs(&specs, &LoadOptions::default()).unwrap();
    assert_eq!(logs.len(), 2);
    assert_eq!(logs[1].len(), 2000);
    assert_eq!(
        logs[0].len(),
        mavid::ingest::FlightLog::read(&clean).unwrap().len()
    );
    let opts = LoadOptions {
        from: Some(40.0),
        to: Some(50.0),
        ..LoadOptions::default()
    };
    assert_eq!(load_log(&specs[1], &opts).unwrap().len(), 333);
    // The same map given for all logs.
    let opts = LoadOptions {
        map: Some(map.clone()),
        ..LoadOptions::default()
    };
    assert_eq!(
        load_log(&LogSpec::parse(csv.to_str().unwrap()), &opts)
            .unwrap()
            .len(),
        2000
    );
    let dir = tempfile::tempdir().unwrap();
    let servo = sample_map(&dir);
    let opts = LoadOptions {
        map: Some(servo.clone()),
        ..LoadOptions::default()
    };
    // The sample was logged on the ground: an airspeed of 0 makes it unusable for
    // identification, named by channel, and readable when implausible values only warn.
    let e = load_log(&LogSpec::parse(ULG), &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("V: airspeed outside 0 < V <= 100 m/s"), "{e}");
    let opts = LoadOptions {
        map: Some(servo),
        implausible_as_warnings: true,
        ..LoadOptions::default()
    };
    let log = load_log(&LogSpec::parse(ULG), &opts).unwrap();
    assert_eq!(log.len(), 640);
    assert!(log.warnings.iter().any(|w| w.contains("V: airspeed")));
    // A ULog without a map: the missing controls are named.
    let e = load_log(&LogSpec::parse(ULG), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("de_l, de_r, dr, thr"), "{e}");
}

#[test]
fn log_info_command() {
    let csv = repo("tests/data/flight_csv/ethz_ddd_fixedwing_model.csv.gz");
    let map = repo("flight_logs/maps/ethz_ddd_fixedwing_model.toml");
    let spec = format!("{}:{}", csv.display(), map.display());
    let o = mavid(&["log-info", &spec, "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "mapped-csv");
    assert_eq!(v["rows"], 2000);
    assert_eq!(v["t_start"], 30.0);
    assert!((v["duration"].as_f64().unwrap() - 59.97).abs() < 1e-9);
    assert!((v["rate_hz"].as_f64().unwrap() - 1.0 / 0.03).abs() < 1e-6);
    assert_eq!(v["nan_rows"], 0);
    assert_eq!(v["gaps"].as_array().unwrap().len(), 0);
    assert!((v["channels"]["V"]["min"].as_f64().unwrap() - 7.5462).abs() < 1e-3);
    assert!((v["channels"]["V"]["max"].as_f64().unwrap() - 49.81).abs() < 0.01);
    assert!(v["channels"]["az"]["min"].as_f64().unwrap() < -9.0);
    assert_eq!(v["channels"]["thr"]["max"], 0.0);

    // --map and a segment, human output.
    let o = mavid(&[
        "log-info",
        csv.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
        "--from",
        "40",
        "--to",
        "50",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("333 rows") && text.contains("channel") && text.contains("still air"),
        "{text}"
    );

    // ULog with a servo map at 50 Hz: per-topic table in the JSON.
    let dir = tempfile::tempdir().unwrap();
    let servo = sample_map(&dir);
    let o = mavid(&[
        "log-info",
        &format!("{ULG}:{}", servo.display()),
        "--rate",
        "50",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "ulog");
    assert_eq!(v["rows"], 320);
    let topics = v["topics"].as_array().unwrap();
    let att = topics
        .iter()
        .find(|t| t["topic"] == "vehicle_attitude")
        .unwrap();
    assert_eq!(att["messages"], 1298);
    assert_eq!(att["gaps"].as_array().unwrap().len(), 1);
    assert!(v["nan_rows"].as_u64().unwrap() > 0);
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("(t = 20.329")),
        "{w:?}"
    );

    // Unusable input: exit 2, the error names the file and what is missing.
    let o = mavid(&["log-info", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("ethz_ddd_fixedwing_model.csv") && e.contains("missing column(s) t, V"),
        "{e}"
    );
    let o = mavid(&["log-info", &spec, "--from", "200"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("outside the log"));
}

#[test]
fn gzip_logs_read_as_the_plain_file_with_the_same_errors() {
    use mavid::ingest::FlightLog;
    let dir = tempfile::tempdir().unwrap();
    let text = mavid::ingest::read_text(&flight("clean.csv.gz")).unwrap();
    let plain = dir.path().join("clean.csv");
    std::fs::write(&plain, &text).unwrap();
    let a = FlightLog::read(&plain).unwrap();
    let b = FlightLog::read(&flight("clean.csv.gz")).unwrap();
    assert_eq!(a.len(), 9001);
    assert_eq!(a.table.names(), b.table.names());
    for n in a.table.names() {
        let bits = |l: &FlightLog| -> Vec<u64> {
            l.table
                .get(n)
                .unwrap()
                .iter()
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "{n}");
    }
    // A compressed log under a plain .csv name is recognised by its magic bytes.
    let renamed = dir.path().join("renamed.csv");
    std::fs::copy(flight("clean.csv.gz"), &renamed).unwrap();
    assert_eq!(FlightLog::read(&renamed).unwrap().len(), 9001);

    // A bad cell: the same error, line and column as the plain file, naming the .gz.
    let mut lines: Vec<String> = text.lines().take(40).map(str::to_string).collect();
    let qi = lines[0].split(',').position(|h| h == "q").unwrap();
    let mut cells: Vec<String> = lines[30].split(',').map(str::to_string).collect();
    cells[qi] = "0.0x1".into();
    lines[30] = cells.join(",");
    let bad = lines.join("\n") + "\n";
    let bad_plain = dir.path().join("bad.csv");
    let bad_gz = dir.path().join("bad.csv.gz");
    std::fs::write(&bad_plain, &bad).unwrap();
    std::fs::write(&bad_gz, gzip_bytes(bad.as_bytes())).unwrap();
    let ep = FlightLog::read(&bad_plain).unwrap_err().to_string();
    let eg = FlightLog::read(&bad_gz).unwrap_err().to_string();
    assert!(ep.contains("line 31") && ep.contains("\"q\""), "{ep}");
    assert_eq!(eg, ep.replace("bad.csv", "bad.csv.gz"));

    // A cut gzip stream: an error naming the file, never a partial log.
    let packed = std::fs::read(flight("clean.csv.gz")).unwrap();
    let cut = dir.path().join("cut.csv.gz");
    std::fs::write(&cut, &packed[..packed.len() / 2]).unwrap();
    let e = FlightLog::read(&cut).unwrap_err().to_string();
    assert!(e.contains("cut.csv.gz") && e.contains("gzip"), "{e}");
}
