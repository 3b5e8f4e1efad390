use super::*;
use proptest::prelude::*;

const SEAPATH: &str = include_str!("../../../config/data/NBP1406_seap-2014-08-01.nmea");

#[test]
fn tss1_real_examples_and_signs() {
    // The examples of the issue: heave -3 cm and -16 cm, positive up in TSS1.
    let a = parse_tss1(b":000064 -0003U 0007 -0056\r\n").unwrap();
    assert_eq!(a.heave_m, -0.03);
    assert_eq!(
        a.status,
        Tss1Status {
            aiding: b'U',
            settled: true
        }
    );
    assert!((a.roll_deg - 0.07).abs() < 1e-12 && (a.pitch_deg + 0.56).abs() < 1e-12);
    assert!((a.vertical_acc_m_s2 - 100.0 * 0.0625e-2).abs() < 1e-12);
    let b = parse_tss1(b":1A4770 -0016H 0429 -0680").unwrap();
    assert_eq!(b.heave_m, -0.16);
    assert_eq!(b.status.aiding, b'H');
    assert!((b.horizontal_acc_m_s2 - 26.0 * 3.835e-2).abs() < 1e-12);
    assert!((b.roll_deg - 4.29).abs() < 1e-12 && (b.pitch_deg + 6.80).abs() < 1e-12);
    // Positive heave has a space for its sign; lower case = settling; vertical acc is signed.
    let c = parse_tss1(b":00FFFF  0123g-0001  0000\n").unwrap();
    assert_eq!(c.heave_m, 1.23);
    assert_eq!(
        c.status,
        Tss1Status {
            aiding: b'G',
            settled: false
        }
    );
    assert!((c.vertical_acc_m_s2 + 0.0625e-2).abs() < 1e-15);
    assert_eq!(
        parse_tss1(b":000064 -0003X 0007 -0056"),
        Err(Tss1Error::Status('X'))
    );
    assert_eq!(
        parse_tss1(b":000064 -0003U 0007 -005"),
        Err(Tss1Error::Length(24))
    );
}

#[test]
fn tss1_round_trips_through_its_formatter() {
    let t = Tss1 {
        horizontal_acc_m_s2: 0.3835,
        vertical_acc_m_s2: -1.25,
        heave_m: -0.37,
        status: Tss1Status {
            aiding: b'F',
            settled: true,
        },
        roll_deg: -1.5,
        pitch_deg: 2.25,
    };
    let s = format_tss1(&t);
    assert_eq!(s.len(), 27);
    let back = parse_tss1(s.as_bytes()).unwrap();
    assert!(
        (back.heave_m - t.heave_m).abs() < 1e-12
            && (back.vertical_acc_m_s2 - t.vertical_acc_m_s2).abs() < 1e-12
    );
    assert_eq!(back.status, t.status);
}

#[test]
fn seapath_log_all_sentences_valid() {
    let (mut heave, mut quality, mut other) = (Vec::new(), 0, 0);
    for line in SEAPATH.lines() {
        match parse_stamped(line).unwrap_or_else(|e| panic!("{line}: {e}")) {
            (Some(_), NmeaSentence::Psxn23(s)) => heave.push(s.heave_m),
            (Some(_), NmeaSentence::Psxn20(q)) => {
                quality += 1;
                assert_eq!(
                    q,
                    Psxn20 {
                        horizontal: 1,
                        height: 0,
                        heading: 0,
                        roll_pitch: 0
                    }
                );
            }
            (Some(_), NmeaSentence::Other) => other += 1,
            (None, _) => panic!("{line}: no time stamp"),
        }
    }
    assert_eq!(heave.len(), 714);
    assert!(quality > 700 && other > 2000);
    // First sentence: 0.78 m positive down = -0.78 m up.
    assert_eq!(heave[0], -0.78);
}

#[test]
fn nmea_errors_by_kind() {
    assert_eq!(
        parse_nmea("$PSXN,23,0.58,-1.09,218.83,9.78*1F")
            .unwrap_err()
            .reject(),
        Reject::Checksum
    );
    assert_eq!(
        parse_nmea("$PSXN,23,0.58,-1.09,218.83,0.78")
            .unwrap_err()
            .reject(),
        Reject::Malformed
    );
    assert_eq!(
        parse_nmea("PSXN,23*00").unwrap_err().reject(),
        Reject::Malformed
    );
    let with_cs = |body: &str| format!("${body}*{:02X}", body.bytes().fold(0u8, |a, b| a ^ b));
    assert_eq!(
        parse_nmea(&with_cs("PSXN,23,0.5,0.1,200.0,99.0")),
        Err(NmeaError::OutOfRange("heave"))
    );
    assert_eq!(
        parse_nmea(&with_cs("PSXN,23,0.5,0.1,400.0,0.1")),
        Err(NmeaError::OutOfRange("heading"))
    );
    assert_eq!(
        parse_nmea(&with_cs("PSXN,23,0.5,0.1,200.0,NaN")),
        Err(NmeaError::OutOfRange("heave"))
    );
    assert_eq!(
        parse_nmea(&with_cs("PSXN,20,1,0,3,0")),
        Err(NmeaError::OutOfRange("heading"))
    );
    assert_eq!(
        parse_nmea(&with_cs("GPHDT,218.83,T")),
        Ok(NmeaSentence::Other)
    );
}

proptest! {
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        let _ = parse_tss1(&bytes);
        let s = String::from_utf8_lossy(&bytes);
        let _ = parse_nmea(&s);
        let _ = parse_stamped(&s);
    }

    /// Any single-byte change of a valid $PSXN,23 line is caught (checksum, layout) or leaves a
    /// value inside the accepted ranges. (The XOR checksum catches every single-byte change.)
    #[test]
    fn corrupted_nmea_is_detected_or_harmless(i in 0usize..38, b in any::<u8>()) {
        let good = "$PSXN,23,0.58,-1.09,218.83,0.78*1F";
        let mut v = good.as_bytes().to_vec();
        let i = i % v.len();
        prop_assume!(v[i] != b);
        v[i] = b;
        let s = String::from_utf8_lossy(&v).to_string();
        match parse_nmea(&s) {
            Err(_) => {}
            Ok(NmeaSentence::Psxn23(p)) => prop_assert!(p.heave_m.abs() <= MAX_HEAVE_M && p.heave_m.is_finite()),
            Ok(_) => {}
        }
    }

    /// TSS1 has no checksum: a corrupted byte is caught by the layout, or yields values inside the
    /// format's own range (±99.99 m heave), which the feeder's outlier check must then judge.
    #[test]
    fn corrupted_tss1_is_detected_or_in_range(i in 0usize..25, b in any::<u8>()) {
        let mut v = b":1A4770 -0016H 0429 -0680".to_vec();
        prop_assume!(v[i] != b);
        v[i] = b;
        if let Ok(t) = parse_tss1(&v) {
            prop_assert!(t.heave_m.abs() <= 99.99 && t.roll_deg.abs() <= 99.99 && t.pitch_deg.abs() <= 99.99);
        }
    }
}
