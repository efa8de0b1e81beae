//! Table-driven CRCs used by AUTOSAR end-to-end protection (non-reflected, MSB first).
//!
//! | name | poly | init | xorout | check ("123456789") |
//! |---|---|---|---|---|
//! | CRC8 SAE-J1850 | 0x1D | 0xFF | 0xFF | 0x4B |
//! | CRC8H2F (AUTOSAR) | 0x2F | 0xFF | 0xFF | 0xDF |
//! | CRC16 CCITT-FALSE | 0x1021 | 0xFFFF | 0x0000 | 0x29B1 |
//!
//! The `*_update` functions take and return the raw shift register (no xorout), so a CRC can be
//! computed over several slices — exactly how the E2E profiles chain data id and payload.

const fn table8(poly: u8) -> [u8; 256] {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u8;
        let mut b = 0;
        while b < 8 {
            c = if c & 0x80 != 0 { (c << 1) ^ poly } else { c << 1 };
            b += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

const fn table16(poly: u16) -> [u16; 256] {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u16) << 8;
        let mut b = 0;
        while b < 8 {
            c = if c & 0x8000 != 0 { (c << 1) ^ poly } else { c << 1 };
            b += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static J1850: [u8; 256] = table8(0x1D);
static H2F: [u8; 256] = table8(0x2F);
static CCITT: [u16; 256] = table16(0x1021);

/// Bytes from the end of a CRC'd stream that [`J1850_BY_DISTANCE`] and its siblings cover.
pub(crate) const MAX_DISTANCE: usize = 8;

/// `t[k - 1][b]`: the CRC8 register (polynomial `poly`) after byte `b` and then `k - 1` zero
/// bytes, from a zero register — the share of a byte `k` bytes from the end of the stream.
const fn distance_tables8(poly: u8) -> [[u8; 256]; MAX_DISTANCE] {
    let t = table8(poly);
    let mut d = [[0u8; 256]; MAX_DISTANCE];
    d[0] = t;
    let mut k = 1;
    while k < MAX_DISTANCE {
        let mut b = 0;
        while b < 256 {
            // One more zero byte: the register goes through the table once more.
            d[k][b] = t[d[k - 1][b] as usize];
            b += 1;
        }
        k += 1;
    }
    d
}

/// [`distance_tables8`] for a CRC16.
const fn distance_tables16(poly: u16) -> [[u16; 256]; MAX_DISTANCE] {
    let t = table16(poly);
    let mut d = [[0u16; 256]; MAX_DISTANCE];
    let mut b = 0;
    while b < 256 {
        d[0][b] = t[b];
        b += 1;
    }
    let mut k = 1;
    while k < MAX_DISTANCE {
        let mut b = 0;
        while b < 256 {
            let s = d[k - 1][b];
            d[k][b] = (s << 8) ^ t[(s >> 8) as usize];
            b += 1;
        }
        k += 1;
    }
    d
}

/// Byte shares by distance from the end for CRC8 0x1D (E2E profiles 1 and 11).
pub(crate) static J1850_BY_DISTANCE: [[u8; 256]; MAX_DISTANCE] = distance_tables8(0x1D);
/// Byte shares by distance from the end for CRC8H2F 0x2F (profile 2).
pub(crate) static H2F_BY_DISTANCE: [[u8; 256]; MAX_DISTANCE] = distance_tables8(0x2F);
/// Byte shares by distance from the end for CRC16 0x1021 (profile 5).
pub(crate) static CCITT_BY_DISTANCE: [[u16; 256]; MAX_DISTANCE] = distance_tables16(0x1021);

/// Continue a CRC8 with polynomial 0x1D from register `crc` over `data`.
pub fn crc8_j1850_update(mut crc: u8, data: &[u8]) -> u8 {
    for &b in data {
        crc = J1850[usize::from(crc ^ b)];
    }
    crc
}

/// CRC8 SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF.
pub fn crc8_j1850(data: &[u8]) -> u8 {
    crc8_j1850_update(0xFF, data) ^ 0xFF
}

/// Continue a CRC8 with polynomial 0x2F from register `crc` over `data`.
pub fn crc8h2f_update(mut crc: u8, data: &[u8]) -> u8 {
    for &b in data {
        crc = H2F[usize::from(crc ^ b)];
    }
    crc
}

/// CRC8H2F (AUTOSAR): poly 0x2F, init 0xFF, xorout 0xFF.
pub fn crc8h2f(data: &[u8]) -> u8 {
    crc8h2f_update(0xFF, data) ^ 0xFF
}

/// Continue a CRC16 with polynomial 0x1021 from register `crc` over `data`.
pub fn crc16_ccitt_update(mut crc: u16, data: &[u8]) -> u16 {
    for &b in data {
        crc = (crc << 8) ^ CCITT[usize::from((crc >> 8) as u8 ^ b)];
    }
    crc
}

/// CRC16 CCITT-FALSE: poly 0x1021, init 0xFFFF, no xorout.
pub fn crc16_ccitt_false(data: &[u8]) -> u16 {
    crc16_ccitt_update(0xFFFF, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CHECK: &[u8] = b"123456789";

    #[test]
    fn check_values() {
        assert_eq!(crc8_j1850(CHECK), 0x4B);
        assert_eq!(crc8h2f(CHECK), 0xDF);
        assert_eq!(crc16_ccitt_false(CHECK), 0x29B1);
        // The effective CRC of E2E profiles 1 and 11: poly 0x1D, init 0x00, no xorout.
        assert_eq!(crc8_j1850_update(0x00, CHECK), 0x37);
    }

    #[test]
    fn chaining_equals_one_pass() {
        let (a, b) = CHECK.split_at(4);
        assert_eq!(crc8_j1850_update(crc8_j1850_update(0xFF, a), b) ^ 0xFF, 0x4B);
        assert_eq!(crc16_ccitt_update(crc16_ccitt_update(0xFFFF, a), b), 0x29B1);
    }

    #[test]
    fn distance_tables_are_a_byte_then_zeros_from_a_zero_register() {
        for k in 1..=MAX_DISTANCE {
            for b in 0..=255u8 {
                let mut stream = vec![0u8; k];
                stream[0] = b;
                assert_eq!(J1850_BY_DISTANCE[k - 1][usize::from(b)], crc8_j1850_update(0, &stream));
                assert_eq!(H2F_BY_DISTANCE[k - 1][usize::from(b)], crc8h2f_update(0, &stream));
                assert_eq!(
                    CCITT_BY_DISTANCE[k - 1][usize::from(b)],
                    crc16_ccitt_update(0, &stream)
                );
            }
        }
    }

    #[test]
    fn table_matches_bitwise_definition() {
        // Bit-at-a-time reference for every single byte and both init values.
        fn bitwise(poly: u8, init: u8, data: &[u8]) -> u8 {
            let mut c = init;
            for &b in data {
                c ^= b;
                for _ in 0..8 {
                    c = if c & 0x80 != 0 { (c << 1) ^ poly } else { c << 1 };
                }
            }
            c
        }
        for x in 0..=255u8 {
            assert_eq!(crc8_j1850_update(0xFF, &[x, 0x5A]), bitwise(0x1D, 0xFF, &[x, 0x5A]));
            assert_eq!(crc8h2f_update(0x00, &[x]), bitwise(0x2F, 0x00, &[x]));
        }
    }
}
