//! TSS1, the de-facto heave telegram: `:aabbbb shhhhxsrrrr spppp<CR><LF>` (27 bytes).
//!
//! | field | bytes | meaning |
//! |---|---|---|
//! | `aa` | 1-2 | horizontal acceleration, hex, 3.835 cm/s² per bit |
//! | `bbbb` | 3-6 | vertical acceleration, hex, 16-bit two's complement, 0.0625 cm/s² per bit |
//! | `s hhhh` | 8-12 | heave, cm, sign character (space = +, `-` = −), **positive up** |
//! | `x` | 13 | status: `U`/`u` unaided, `G`/`g` GPS-aided, `H`/`h` heading-aided, `F`/`f` fully aided; upper case settled, lower case settling |
//! | `s rrrr` | 14-18 | roll, 0.01° |
//! | `s pppp` | 20-24 | pitch, 0.01° |

/// One TSS1 telegram, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tss1 {
    pub horizontal_acc_m_s2: f64,
    pub vertical_acc_m_s2: f64,
    /// m, positive up.
    pub heave_m: f64,
    pub status: Tss1Status,
    pub roll_deg: f64,
    pub pitch_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tss1Status {
    /// `U`, `G`, `H` or `F`.
    pub aiding: u8,
    /// Upper case: the unit's filters have settled.
    pub settled: bool,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Tss1Error {
    #[error("TSS1: {0} bytes, expected 25 (27 with CR LF)")]
    Length(usize),
    #[error("TSS1: byte {0} is not what the format has there")]
    Layout(usize),
    #[error("TSS1: unknown status character {0:?}")]
    Status(char),
}

impl Tss1Error {
    pub fn reject(&self) -> crate::Reject {
        crate::Reject::Malformed
    }
}

fn hex(b: &[u8], at: usize) -> Result<u32, Tss1Error> {
    let mut v = 0u32;
    for (i, &c) in b.iter().enumerate() {
        let d = (c as char).to_digit(16).ok_or(Tss1Error::Layout(at + i))?;
        v = v * 16 + d;
    }
    Ok(v)
}

fn signed(sign: u8, digits: &[u8], at: usize) -> Result<i32, Tss1Error> {
    let s = match sign {
        b' ' | b'+' => 1,
        b'-' => -1,
        _ => return Err(Tss1Error::Layout(at)),
    };
    let mut v = 0i32;
    for (i, &c) in digits.iter().enumerate() {
        if !c.is_ascii_digit() {
            return Err(Tss1Error::Layout(at + 1 + i));
        }
        v = v * 10 + i32::from(c - b'0');
    }
    Ok(s * v)
}

/// Parses one telegram; a trailing CR LF (or LF) is allowed.
pub fn parse_tss1(line: &[u8]) -> Result<Tss1, Tss1Error> {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    if line.len() != 25 {
        return Err(Tss1Error::Length(line.len()));
    }
    if line[0] != b':' {
        return Err(Tss1Error::Layout(0));
    }
    if line[7] != b' ' {
        return Err(Tss1Error::Layout(7));
    }
    if line[19] != b' ' {
        return Err(Tss1Error::Layout(19));
    }
    let h = hex(&line[1..3], 1)?;
    let v = hex(&line[3..7], 3)? as u16 as i16;
    let heave_cm = signed(line[8], &line[9..13], 8)?;
    let x = line[13];
    let status = match x.to_ascii_uppercase() {
        a @ (b'U' | b'G' | b'H' | b'F') => Tss1Status {
            aiding: a,
            settled: x.is_ascii_uppercase(),
        },
        _ => return Err(Tss1Error::Status(x as char)),
    };
    let roll = signed(line[14], &line[15..19], 14)?;
    let pitch = signed(line[20], &line[21..25], 20)?;
    Ok(Tss1 {
        horizontal_acc_m_s2: f64::from(h) * 3.835e-2,
        vertical_acc_m_s2: f64::from(v) * 0.0625e-2,
        heave_m: f64::from(heave_cm) * 1e-2,
        status,
        roll_deg: f64::from(roll) * 0.01,
        pitch_deg: f64::from(pitch) * 0.01,
    })
}

/// Formats a telegram (for `ahc mru-sim` and tests): the inverse of [`parse_tss1`], values rounded to
/// the format's resolution and saturated to its range.
pub fn format_tss1(t: &Tss1) -> String {
    let h = (t.horizontal_acc_m_s2 / 3.835e-2).round().clamp(0.0, 255.0) as u32;
    let v = (t.vertical_acc_m_s2 / 0.0625e-2)
        .round()
        .clamp(-32768.0, 32767.0) as i16 as u16;
    let s = |x: f64, scale: f64| {
        let n = (x * scale).round().clamp(-9999.0, 9999.0) as i32;
        format!("{}{:04}", if n < 0 { '-' } else { ' ' }, n.abs())
    };
    let x = if t.status.settled {
        t.status.aiding
    } else {
        t.status.aiding.to_ascii_lowercase()
    } as char;
    format!(
        ":{h:02X}{v:04X} {}{x}{} {}\r\n",
        s(t.heave_m, 100.0),
        s(t.roll_deg, 100.0),
        s(t.pitch_deg, 100.0)
    )
}
