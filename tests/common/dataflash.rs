//! A small ArduPilot DataFlash writer for the tests: an ArduPlane-like flight of known
//! sinusoids, written as a binary `.bin` (FMT, UNIT, MULT, FMTU and data records, packed
//! little-endian with ArduPilot's scalings) or a text `.log` (comma-separated, values as
//! ArduPilot's text logs write them: scaled).

use std::f64::consts::TAU;

/// Start of the flight (µs since boot).
pub const T0_US: u64 = 1_000_000;
/// Length of the flight (s).
pub const DURATION: f64 = 4.0;
/// The airspeed records of this window (s since boot) are left out: a gap.
pub const ARSP_GAP: (f64, f64) = (2.0, 2.5);

/// GPS week and milliseconds of the week at boot (pymavlink sets its clock from them).
const GPS_WEEK: f64 = 2300.0;
const GPS_MS_OF_WEEK: f64 = 100_000_000.0;

/// Roll (deg) at time `t` (s since boot).
pub fn roll_deg(t: f64) -> f64 {
    10.0 * (TAU * 0.25 * t).sin()
}
/// Pitch (deg).
pub fn pitch_deg(t: f64) -> f64 {
    5.0 + 2.0 * (TAU * 0.5 * t).cos()
}
/// Yaw (deg, 0..360): 350 deg turning right at 20 deg/s, across north.
pub fn yaw_deg(t: f64) -> f64 {
    (350.0 + 20.0 * (t - 1.0)).rem_euclid(360.0)
}
/// Body rates (rad/s).
pub fn gyro(t: f64) -> [f64; 3] {
    [
        0.2 * (TAU * 0.5 * t).sin(),
        0.1 * (TAU * 0.5 * t).cos(),
        0.35,
    ]
}
/// Specific force (m/s², body FRD).
pub fn acc(t: f64) -> [f64; 3] {
    [0.5, 0.1 * t, -9.8 + 0.3 * (TAU * t).sin()]
}
/// True airspeed (m/s).
pub fn airspeed(t: f64) -> f64 {
    18.0 + t.sin()
}
/// Barometric altitude (m), pressure (Pa), temperature (degC).
pub fn baro(t: f64) -> (f64, f64, f64) {
    let alt = 50.0 + 2.0 * t;
    (alt, 100_000.0 - 12.0 * alt, 20.0)
}
/// EKF velocity VN, VE, VD (m/s) and position PN, PE, PD (m).
pub fn ekf(t: f64) -> [f64; 6] {
    [17.0, 3.0, -2.0, 17.0 * t, 3.0 * t, -50.0 - 2.0 * t]
}
/// GPS latitude, longitude (deg), altitude (m), ground speed (m/s).
pub fn gps(t: f64) -> (f64, f64, f64, f64) {
    (
        47.3977 + 1e-5 * t,
        8.5456 + 2e-5 * t,
        480.0 + 2.0 * t,
        17.26,
    )
}
/// Servo PWM (µs): C1 left elevon, C2 right elevon, C3 throttle, C4 rudder.
pub fn pwm(t: f64) -> [u16; 4] {
    let s = (200.0 * (TAU * 0.5 * t).sin()).round();
    [
        (1500.0 + s) as u16,
        (1500.0 - s) as u16,
        1600,
        (1500.0 + (100.0 * (TAU * 0.25 * t).cos()).round()) as u16,
    ]
}

/// A servo map for the flight: C1, C2 elevons (±20 deg over 1000..2000 µs), C4 rudder, C3
/// throttle.
pub const SERVO_MAP: &str = r#"
format = "mavid-servo-map"
topic = "RCOU"
[de_l]
field = "C1"
range = [1000, 2000]
deg = [-20, 20]
[de_r]
field = "C2"
range = [1000, 2000]
deg = [-20, 20]
[dr]
field = "C4"
range = [1000, 2000]
rad = [-0.3, 0.3]
[thr]
field = "C3"
range = [1000, 2000]
"#;

/// One message definition: id, name, format characters, labels, unit ids, multiplier ids.
struct Def {
    id: u8,
    name: &'static str,
    chars: &'static str,
    labels: &'static str,
    units: &'static str,
    mults: &'static str,
}

const DEFS: [Def; 7] = [
    Def {
        id: 10,
        name: "IMU",
        chars: "QBffffff",
        labels: "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ",
        units: "s#EEEooo",
        mults: "F-000000",
    },
    Def {
        id: 11,
        name: "ATT",
        chars: "QccccCC",
        labels: "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw",
        units: "sdddddd",
        mults: "FBBBBBB",
    },
    Def {
        id: 12,
        name: "ARSP",
        chars: "QBff",
        labels: "TimeUS,I,Airspeed,DiffPress",
        units: "s#nP",
        mults: "F-00",
    },
    Def {
        id: 13,
        name: "BARO",
        chars: "QBffc",
        labels: "TimeUS,I,Alt,Press,Temp",
        units: "s#mPO",
        mults: "F-00B",
    },
    Def {
        id: 14,
        name: "GPS",
        chars: "QBIHLLei",
        labels: "TimeUS,I,GMS,GWk,Lat,Lng,Alt,Spd",
        units: "s#--DUmn",
        mults: "F---GGBB",
    },
    Def {
        id: 15,
        name: "XKF1",
        chars: "QBffffff",
        labels: "TimeUS,C,VN,VE,VD,PN,PE,PD",
        units: "s#nnnmmm",
        mults: "F-000000",
    },
    Def {
        id: 16,
        name: "RCOU",
        chars: "QHHHH",
        labels: "TimeUS,C1,C2,C3,C4",
        units: "sYYYY",
        mults: "F----",
    },
];

/// UNIT ids and labels, MULT ids and multipliers the definitions use.
const UNITS: [(char, &str); 11] = [
    ('s', "s"),
    ('#', "instance"),
    ('E', "rad/s"),
    ('o', "m/s/s"),
    ('d', "deg"),
    ('n', "m/s"),
    ('P', "Pa"),
    ('m', "m"),
    ('O', "degC"),
    ('D', "deglatitude"),
    ('U', "deglongitude"),
];
const UNIT_PWM: (char, &str) = ('Y', "us");
const MULTS: [(char, f64); 5] = [
    ('-', 0.0),
    ('0', 1.0),
    ('B', 1e-2),
    ('F', 1e-6),
    ('G', 1e-7),
];

/// The records of the flight, in time order: (definition index, time µs, values after
/// TimeUS, in logged units).
fn records() -> Vec<(usize, u64, Vec<f64>)> {
    let mut out = Vec::new();
    let steps = |hz: f64| (0..=(DURATION * hz) as usize).map(move |k| k as f64 / hz);
    let mut add = |d: usize, hz: f64, f: &dyn Fn(f64) -> Option<Vec<f64>>| {
        for s in steps(hz) {
            let us = T0_US + (s * 1e6).round() as u64;
            let t = us as f64 * 1e-6;
            if let Some(v) = f(t) {
                out.push((d, us, v));
            }
        }
    };
    add(0, 100.0, &|t| {
        let (g, a) = (gyro(t), acc(t));
        Some(vec![0.0, g[0], g[1], g[2], a[0], a[1], a[2]])
    });
    add(1, 50.0, &|t| {
        Some(vec![0.0, roll_deg(t), 0.0, pitch_deg(t), 0.0, yaw_deg(t)])
    });
    add(2, 20.0, &|t| {
        let inside = t > ARSP_GAP.0 + 1e-9 && t < ARSP_GAP.1 - 1e-9;
        (!inside).then(|| vec![0.0, airspeed(t), 120.0])
    });
    add(3, 20.0, &|t| {
        let (a, p, c) = baro(t);
        Some(vec![0.0, a, p, c])
    });
    add(4, 5.0, &|t| {
        let (la, lo, al, sp) = gps(t);
        let gms = (GPS_MS_OF_WEEK + t * 1e3).round();
        Some(vec![0.0, gms, GPS_WEEK, la, lo, al, sp])
    });
    add(5, 25.0, &|t| Some([vec![0.0], ekf(t).to_vec()].concat()));
    add(6, 50.0, &|t| {
        Some(pwm(t).iter().map(|&x| x as f64).collect())
    });
    out.sort_by_key(|r| r.1);
    out
}

fn pad(s: &str, n: usize) -> Vec<u8> {
    let mut v = s.as_bytes().to_vec();
    v.resize(n, 0);
    v
}

fn size(c: char) -> usize {
    match c {
        'b' | 'B' | 'M' => 1,
        'h' | 'H' | 'c' | 'C' => 2,
        'i' | 'I' | 'f' | 'n' | 'e' | 'E' | 'L' => 4,
        'd' | 'q' | 'Q' => 8,
        'N' => 16,
        _ => 64,
    }
}

/// One binary record: header, then each value packed as its format character says.
fn pack(id: u8, chars: &str, vals: &[f64], strs: &[&str]) -> Vec<u8> {
    let mut r = vec![0xA3, 0x95, id];
    let (mut vi, mut si) = (0, 0);
    for c in chars.chars() {
        if matches!(c, 'n' | 'N' | 'Z') {
            r.extend(pad(strs[si], size(c)));
            si += 1;
            continue;
        }
        let x = vals[vi];
        vi += 1;
        match c {
            'b' => r.push(x as i8 as u8),
            'B' | 'M' => r.push(x as u8),
            'h' => r.extend((x as i16).to_le_bytes()),
            'H' => r.extend((x as u16).to_le_bytes()),
            'c' => r.extend(((x * 100.0).round() as i16).to_le_bytes()),
            'C' => r.extend(((x * 100.0).round() as u16).to_le_bytes()),
            'e' => r.extend(((x * 100.0).round() as i32).to_le_bytes()),
            'E' => r.extend(((x * 100.0).round() as u32).to_le_bytes()),
            'L' => r.extend(((x * 1e7).round() as i32).to_le_bytes()),
            'i' => r.extend((x as i32).to_le_bytes()),
            'I' => r.extend((x as u32).to_le_bytes()),
            'f' => r.extend((x as f32).to_le_bytes()),
            'd' => r.extend(x.to_le_bytes()),
            'q' => r.extend((x as i64).to_le_bytes()),
            _ => r.extend((x as u64).to_le_bytes()),
        }
    }
    r
}

/// FMT record of a definition (binary).
fn fmt_bin(id: u8, name: &str, chars: &str, labels: &str) -> Vec<u8> {
    let len = 3 + chars.chars().map(size).sum::<usize>();
    let mut r = vec![0xA3, 0x95, 128, id, len as u8];
    r.extend(pad(name, 4));
    r.extend(pad(chars, 16));
    r.extend(pad(labels, 64));
    r
}

/// The GPS `Spd` field is stored in cm/s (`i` with multiplier 1e-2, MULT id `B`).
fn stored(d: &Def, label: &str, x: f64) -> f64 {
    if d.name == "GPS" && label == "Spd" {
        (x * 100.0).round()
    } else {
        x
    }
}

/// The flight as a binary DataFlash log.
pub fn binary() -> Vec<u8> {
    let mut b = fmt_bin(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
    let meta = [
        (1u8, "UNIT", "QbZ", "TimeUS,Id,Label"),
        (2, "MULT", "Qbd", "TimeUS,Id,Mult"),
        (3, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds"),
    ];
    for (id, n, c, l) in meta {
        b.extend(fmt_bin(id, n, c, l));
    }
    for d in &DEFS {
        b.extend(fmt_bin(d.id, d.name, d.chars, d.labels));
    }
    for (id, label) in UNITS.iter().chain([&UNIT_PWM]) {
        b.extend(pack(1, "QbZ", &[0.0, *id as u8 as f64], &[label]));
    }
    for (id, m) in MULTS {
        b.extend(pack(2, "Qbd", &[0.0, id as u8 as f64, m], &[]));
    }
    for d in &DEFS {
        b.extend(pack(3, "QBNN", &[0.0, d.id as f64], &[d.units, d.mults]));
    }
    for (k, us, vals) in records() {
        let d = &DEFS[k];
        let labels: Vec<&str> = d.labels.split(',').collect();
        let mut v = vec![us as f64];
        for (i, x) in vals.iter().enumerate() {
            v.push(stored(d, labels[i + 1], *x));
        }
        b.extend(pack(d.id, d.chars, &v, &[]));
    }
    b
}

/// The flight as a text DataFlash log (values scaled, unit and multiplier ids as character
/// codes, as pymavlink reads them).
pub fn text() -> String {
    let mut s = String::from("FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n");
    let meta = [
        (1u8, "UNIT", "QbZ", "TimeUS,Id,Label"),
        (2, "MULT", "Qbd", "TimeUS,Id,Mult"),
        (3, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds"),
    ];
    for (id, n, c, l) in meta {
        let len = 3 + c.chars().map(size).sum::<usize>();
        s.push_str(&format!("FMT, {id}, {len}, {n}, {c}, {l}\n"));
    }
    for d in &DEFS {
        let len = 3 + d.chars.chars().map(size).sum::<usize>();
        s.push_str(&format!(
            "FMT, {}, {len}, {}, {}, {}\n",
            d.id, d.name, d.chars, d.labels
        ));
    }
    for (id, label) in UNITS.iter().chain([&UNIT_PWM]) {
        s.push_str(&format!("UNIT, 0, {}, {label}\n", *id as u8));
    }
    for (id, m) in MULTS {
        s.push_str(&format!("MULT, 0, {}, {m:e}\n", id as u8));
    }
    for d in &DEFS {
        s.push_str(&format!("FMTU, 0, {}, {}, {}\n", d.id, d.units, d.mults));
    }
    for (k, us, vals) in records() {
        let d = &DEFS[k];
        let labels: Vec<&str> = d.labels.split(',').collect();
        let chars: Vec<char> = d.chars.chars().collect();
        let mut line = format!("{}, {us}", d.name);
        for (i, x) in vals.iter().enumerate() {
            let x = stored(d, labels[i + 1], *x);
            let v = match chars[i + 1] {
                'c' | 'C' | 'e' | 'E' => format!("{:.2}", x),
                'L' => format!("{:.7}", x),
                'f' => format!("{}", x as f32),
                _ => format!("{x}"),
            };
            line.push_str(&format!(", {v}"));
        }
        line.push('\n');
        s.push_str(&line);
    }
    s
}
