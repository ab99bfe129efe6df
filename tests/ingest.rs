//! Log ingest on the real sample files in ../shared/data (read in place): the column map for
//! the ETH data-driven-dynamics CSV, the PX4 ULog reader, segments and log lists.

mod common;

use common::{repo, shared};
use mavid::ingest::colmap::read_mapped_csv;

#[test]
fn ethz_fixedwing_csv_through_its_column_map() {
    let csv = shared("data/flight_csv/ethz_ddd_fixedwing_model.csv");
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
    // The dive at the end: 44 m/s down, pitch -65 deg, alpha small (-1.9 deg); V = 50.4 m/s.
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
    for name in mavid::ingest::log::REQUIRED {
        assert!(c(name).iter().all(|x| x.is_finite()), "{name}");
    }
}

const ULG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/data/ulog/pyulog_sample_log_small.ulg"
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
        let norm = (0..4).map(|i| q[i][k] * q[i][k]).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "row {k}: |q| = {norm}");
    }
    // Timestamps increase within a topic; on the ground, armed: accelerometer z near -g.
    assert!(att.timestamp.windows(2).all(|w| w[1] > w[0]));
    let sc = u.topic("sensor_combined", 0).unwrap();
    let az = sc.field("accelerometer_m_s2[2]").unwrap();
    assert!(az.iter().all(|&a| (-9.9..-9.4).contains(&a)));
    // The ground-test airspeed is slightly negative, as the README says.
    let tas = u.topic("airspeed", 0).unwrap().field("true_airspeed_m_s").unwrap();
    assert!(tas.iter().all(|&v| (-4.0..0.0).contains(&v)));
}
