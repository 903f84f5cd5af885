//! Numbers as the `.b5r` files write them (`100`, `-0.00119`, `+0.05212`),
//! one to an element or as whitespace-separated readings.
//!
//! Of the readings, a decimal that fits one 8-byte word after its sign
//! (`-0.00119`, their form) is read a word at a time, checked at once
//! against the layout of the reading before it ([`Layout`]); other plain
//! decimals of at most 19 digits, and every number of its own
//! element, by Clinger's fast path ([`plain_decimal`]), with the same one
//! division; other decimal text by
//! fast-float2, which, like `str::parse`, gives the `f64` nearest to the
//! decimal value. Whatever it does not take whole and
//! finite (an error, `inf`, `NaN`, an overflow, text around the number) is
//! read again by `str::parse`, so that every value and every error is the one
//! `str::parse` gives (the tests compare the two bit for bit).

use crate::error::{ErrorKind, clip};

/// Parses one number; surrounding whitespace (`str::trim`) is allowed.
pub(crate) fn parse_f64(text: &str) -> Result<f64, ErrorKind> {
    let t = text.trim();
    if let Some((v, n)) = plain_decimal(t.as_bytes())
        && n == t.len()
    {
        return Ok(v);
    }
    match fast_float2::parse::<f64, _>(t) {
        Ok(v) if v.is_finite() => Ok(v),
        _ => parse_f64_std(t),
    }
}

/// 10ⁿ for the n a plain decimal's fraction may have: each exact in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A plain decimal at the start of `text` (`[+-]digits[.digits]` or
/// `[+-].digits`, at most 19 digits, no exponent) ending at the text's end
/// or at ASCII whitespace: its value and length, or `None` for anything
/// else, left to the general readers.
///
/// Clinger's fast path: with its digits as an integer m ≤ 2⁵³ and f ≤ 22
/// digits after the point, both m and 10ᶠ are exact in `f64`, so the one
/// correctly rounded division m / 10ᶠ is the `f64` nearest to the decimal
/// value, the value `str::parse` gives (negation is exact, and `-0.0`
/// keeps its sign as `str::parse` keeps it).
#[inline]
fn plain_decimal(text: &[u8]) -> Option<(f64, usize)> {
    let (negative, mut i) = match text.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    // Digits as they come, wrapping: the count is checked after, and 19
    // digits never wrap a u64 (10¹⁹ − 1 < 2⁶⁴).
    let mut m: u64 = 0;
    let digits_from = |mut i: usize, m: &mut u64| {
        while let Some(d) = text.get(i).map(|c| c.wrapping_sub(b'0')).filter(|d| *d < 10) {
            *m = m.wrapping_mul(10).wrapping_add(u64::from(d));
            i += 1;
        }
        i
    };
    let int_end = digits_from(i, &mut m);
    let mut frac = 0;
    let mut end = int_end;
    if text.get(int_end) == Some(&b'.') {
        end = digits_from(int_end + 1, &mut m);
        frac = end - int_end - 1;
    }
    let digits = int_end - i + frac;
    i = end;
    let ends = text.get(i).is_none_or(u8::is_ascii_whitespace);
    if digits == 0 || digits > 19 || !ends || m > 1 << 53 || frac >= POW10.len() {
        return None;
    }
    let v = m as f64 / POW10[frac];
    Some((if negative { -v } else { v }, i))
}

/// [`plain_decimal`] for a decimal whose digits and point fit in one
/// 8-byte word after its sign and end at an ASCII whitespace within it
/// (`-0.00119 `, the readings' form), read a word at a time: the same
/// value and length, or `None` for anything else, left to
/// [`plain_decimal`]. It is [`Layout::read`] under the layout of its own
/// word. (The readings keep the layout from one reading to the next.)
#[cfg(test)]
fn word_decimal(text: &[u8]) -> Option<(f64, usize)> {
    Layout::of(text)?.read(text)
}

/// The sign of a number at the start of `text`, and its length.
#[inline(always)]
fn sign(text: &[u8]) -> (bool, usize) {
    match text.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    }
}

const ONES: u64 = 0x0101_0101_0101_0101;

/// The word of the 8 bytes after a number's sign, its bytes xor `'0'`
/// (a digit's byte is then its value).
#[inline(always)]
fn word_at(text: &[u8], s: usize) -> Option<([u8; 8], u64)> {
    let bytes: [u8; 8] = text.get(s..s + 8)?.try_into().ok()?;
    Some((bytes, u64::from_le_bytes(bytes) ^ (0x30 * ONES)))
}

/// The high bit of every byte of `x` (a word xor `'0'`) that is not a
/// digit: its seven low bits plus 0x76 reach 0x80 from 10 up (no carry
/// leaves a byte), or its own high bit is set.
#[inline(always)]
fn not_digit(x: u64) -> u64 {
    (((x & (0x7F * ONES)) + 0x76 * ONES) | x) & (0x80 * ONES)
}

/// Where the point and the separator stand in the word after a decimal's
/// sign (`D.DDDDD ` has its point at byte 1, its separator at byte 7),
/// with the masks that read a decimal of that layout: the readings of a
/// file share one, so [`parse_readings`] finds it once ([`Layout::of`])
/// and checks each reading against it at once ([`Layout::read`]), not
/// byte by byte.
///
/// The point's byte is dropped by shifting the fraction's digits down one
/// byte, and the at most seven digits are combined by fast_float's
/// eight-digit multiplications (leading zero digits shifted in). The
/// integer is the one [`plain_decimal`] forms, so its one division gives
/// the same bits.
#[derive(Clone, Copy, Debug)]
struct Layout {
    /// The separator's byte.
    end: usize,
    /// Bytes `0..=end` of the word, and the non-digits [`not_digit`]
    /// marks there: the point's byte (if any) and the separator's.
    span: u64,
    marks: u64,
    /// The point's byte and its value xor `'0'` (both zero without one).
    point_mask: u64,
    point_bits: u64,
    /// The integer digits' bytes and (shifted down one) the fraction's.
    int: u64,
    frac: u64,
    /// Shifts the n digits to the last n bytes of eight.
    shift: u32,
    /// 10 to the number of fraction digits.
    pow: f64,
}

impl Layout {
    /// The layout of the decimal at the start of `text`, where it is one
    /// [`Layout::read`] takes: digits, at most one point, at least one
    /// digit, and an ASCII whitespace, within the word after the sign.
    #[inline]
    fn of(text: &[u8]) -> Option<Layout> {
        let (_, s) = sign(text);
        let (bytes, x) = word_at(text, s)?;
        let marked = not_digit(x);
        if marked == 0 {
            return None;
        }
        let first = (marked.trailing_zeros() / 8) as usize;
        // Bytes [0, n) of a word, for n ≤ 7.
        let low = |n: usize| (1u64 << (8 * n)) - 1;
        let layout = |end: usize, point: Option<usize>| {
            let mark = |at: usize| 0x80u64 << (8 * at);
            let (n, point_mask, point_bits, int, frac, frac_digits) = match point {
                Some(p) => {
                    let (mask, bits) = (0xFFu64 << (8 * p), u64::from(b'.' ^ 0x30) << (8 * p));
                    (end - 1, mask, bits, low(p), low(end - 1) & !low(p), end - p - 1)
                }
                None => (end, 0, 0, low(end), 0, 0),
            };
            (n > 0 && bytes[end].is_ascii_whitespace()).then(|| Layout {
                end,
                span: u64::MAX >> (8 * (7 - end)),
                marks: mark(end) | point.map_or(0, mark),
                point_mask,
                point_bits,
                int,
                frac,
                shift: (8 * (8 - n)) as u32,
                pow: POW10[frac_digits],
            })
        };
        if bytes[first] == b'.' {
            let rest = marked & !(0x80u64 << (8 * first));
            if rest == 0 {
                return None;
            }
            layout((rest.trailing_zeros() / 8) as usize, Some(first))
        } else {
            layout(first, None)
        }
    }

    /// The decimal at the start of `text` if it has this layout: its value
    /// and length (its separator not counted), as [`plain_decimal`] gives
    /// them; `None` for any other text.
    #[inline(always)]
    fn read(&self, text: &[u8]) -> Option<(f64, usize)> {
        let (negative, s) = sign(text);
        let (_, x) = word_at(text, s)?;
        self.decode(negative, s, x)
    }

    /// [`Layout::read`] of the nine bytes `c` (a sign and its word, or a
    /// word and a byte after it), the word chosen without a branch.
    #[inline(always)]
    fn read_nine(&self, c: &[u8; 9]) -> Option<(f64, usize)> {
        let (negative, s) = sign(c);
        let [w0, w1] = [0, 1].map(|at| {
            let mut w = [0u8; 8];
            w.copy_from_slice(&c[at..at + 8]);
            u64::from_le_bytes(w)
        });
        let x = if s == 1 { w1 } else { w0 } ^ (0x30 * ONES);
        self.decode(negative, s, x)
    }

    /// The readings of this layout that follow one another from
    /// `bytes[pos..]`, each after one separator, pushed to `out`: the
    /// position after the last one's separator, and how many were read.
    /// It stops at anything else, and nine bytes before the end.
    #[inline]
    fn run(&self, bytes: &[u8], mut pos: usize, out: &mut Vec<f64>) -> (usize, usize) {
        let mut count = 0;
        while let Some(c) = bytes.get(pos..pos + 9).and_then(|c| <&[u8; 9]>::try_from(c).ok())
            && let Some((v, n)) = self.read_nine(c)
        {
            out.push(v);
            pos += n + 1;
            count += 1;
        }
        (pos, count)
    }

    /// The decimal of the word `x` (xor `'0'`) after a sign of length `s`,
    /// if it has this layout.
    #[inline(always)]
    fn decode(&self, negative: bool, s: usize, x: u64) -> Option<(f64, usize)> {
        let separator = ((x >> (8 * (self.end & 7))) as u8) ^ 0x30;
        if not_digit(x) & self.span != self.marks
            || x & self.point_mask != self.point_bits
            || !separator.is_ascii_whitespace()
        {
            return None;
        }
        // Most significant digit first in the low byte: shifted up so that
        // the digits are the last n of eight, then fast_float's reduction.
        let v = ((x & self.int) | ((x >> 8) & self.frac)) << self.shift;
        let v = v.wrapping_mul(10).wrapping_add(v >> 8);
        let m = ((v & 0x0000_00FF_0000_00FF).wrapping_mul(0x000F_4240_0000_0064))
            .wrapping_add(((v >> 16) & 0x0000_00FF_0000_00FF).wrapping_mul(0x0000_2710_0000_0001))
            >> 32;
        let v = m as f64 / self.pow;
        Some((if negative { -v } else { v }, s + self.end))
    }
}

/// The reference reading of one trimmed number, and the source of every
/// error.
fn parse_f64_std(t: &str) -> Result<f64, ErrorKind> {
    let v: f64 = t.parse().map_err(|_| ErrorKind::InvalidNumber { text: clip(t) })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ErrorKind::NonFiniteValue { what: "value", index: 0, value: clip(t) })
    }
}

/// A reading that does not parse: its index, its byte offset in the text,
/// and what is wrong (as [`parse_f64`] says it).
#[derive(Debug)]
pub(crate) struct BadReading {
    pub index: usize,
    pub offset: usize,
    pub kind: ErrorKind,
}

/// Appends the readings of `text` to `out`: numbers separated by ASCII
/// whitespace (the separators of `str::split_ascii_whitespace`), each read as
/// [`parse_f64`] reads it.
///
/// The numbers are parsed where they stand in the text, without splitting
/// it into tokens first: a token is looked for only when a number does not
/// end at a separator.
///
/// # Errors
/// The first reading that does not parse.
pub(crate) fn parse_readings(text: &str, out: &mut Vec<f64>) -> Result<(), BadReading> {
    let bytes = text.as_bytes();
    let mut pos = 0;
    let mut index = 0;
    // The layout of the last reading read a word at a time: the next ones
    // are checked against it before any other reading is tried.
    let mut layout: Option<Layout> = None;
    loop {
        while bytes.get(pos).is_some_and(u8::is_ascii_whitespace) {
            pos += 1;
        }
        let Some(rest) = bytes.get(pos..).filter(|r| !r.is_empty()) else {
            return Ok(());
        };
        // A number ends at a separator or at the end, which is skipped with
        // it (`pos` may then pass the end by one).
        if let Some(l) = &layout {
            let (after, count) = l.run(bytes, pos, out);
            if count > 0 {
                (pos, index) = (after, index + count);
                continue;
            }
        }
        let word = Layout::of(rest).and_then(|l| {
            layout = Some(l);
            l.read(rest)
        });
        if let Some((v, n)) = word.or_else(|| plain_decimal(rest)) {
            out.push(v);
            pos += n + 1;
            index += 1;
            continue;
        }
        match fast_float2::parse_partial::<f64, _>(rest) {
            Ok((v, n)) if v.is_finite() && rest.get(n).is_none_or(u8::is_ascii_whitespace) => {
                out.push(v);
                pos += n + 1;
            }
            _ => {
                let len = rest.iter().position(u8::is_ascii_whitespace).unwrap_or(rest.len());
                // Both ends are at ASCII bytes (or the text's ends), so on
                // character boundaries.
                let token = &text[pos..pos + len];
                match parse_f64(token) {
                    Ok(v) => out.push(v),
                    Err(kind) => return Err(BadReading { index, offset: pos, kind }),
                }
                pos += len + 1;
            }
        }
        index += 1;
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// The reading before fast-float2: `str::parse` on the trimmed text.
    fn reference(text: &str) -> Result<u64, String> {
        parse_f64_std(text.trim()).map(f64::to_bits).map_err(|k| format!("{k:?}"))
    }

    fn ours(text: &str) -> Result<u64, String> {
        parse_f64(text).map(f64::to_bits).map_err(|k| format!("{k:?}"))
    }

    /// The readings before: split, then each token read by `str::parse`.
    fn reference_readings(text: &str) -> Result<Vec<u64>, String> {
        let base = text.as_ptr() as usize;
        let mut out = Vec::new();
        for (i, tok) in text.split_ascii_whitespace().enumerate() {
            match parse_f64_std(tok.trim()) {
                Ok(v) => out.push(v.to_bits()),
                Err(k) => return Err(format!("{i} {} {k:?}", tok.as_ptr() as usize - base)),
            }
        }
        Ok(out)
    }

    fn our_readings(text: &str) -> Result<Vec<u64>, String> {
        let mut out = Vec::new();
        match parse_readings(text, &mut out) {
            Ok(()) => Ok(out.into_iter().map(f64::to_bits).collect()),
            Err(b) => Err(format!("{} {} {:?}", b.index, b.offset, b.kind)),
        }
    }

    #[track_caller]
    fn same(text: &str) {
        assert_eq!(ours(text), reference(text), "{text:?}");
        assert_eq!(our_readings(text), reference_readings(text), "{text:?}");
    }

    #[test]
    fn edge_cases_read_as_str_parse_reads_them() {
        let cases = [
            "0",
            "-0",
            "+0",
            "-0.0",
            "100",
            "-0.00119",
            "+0.05212",
            "1.",
            ".5",
            "-.5",
            "1.e5",
            "1E5",
            "1e+5",
            "1e-5",
            "00001.5000",
            // Subnormals, the smallest and largest finite values, and past them.
            "4.9406564584124654e-324",
            "2.4703282292062327e-324",
            "2.4703282292062328e-324",
            "2.2250738585072011e-308",
            "2.2250738585072014e-308",
            "1.7976931348623157e308",
            "1.7976931348623158e308",
            "1.7976931348623159e308",
            "1e-400",
            "-1e-400",
            "1e400",
            "-1e400",
            "1e308",
            "1e309",
            "0e999999999999999999999",
            "1e-999999999999999999999",
            // More digits than a u64 holds, halfway cases.
            "0.1000000000000000055511151231257827021181583404541015625",
            "0.10000000000000000555111512312578270211815834045410156250000001",
            "9007199254740993",
            "9007199254740992.9999999999999999999",
            "123456789012345678901234567890",
            "0.000000000000000000000000000000000000000000001234567890123456789",
            "2.00000000000000011102230246251565404236316680908203125",
            // Refused, or not finite: the errors must be the same.
            "",
            " ",
            "inf",
            "-inf",
            "+infinity",
            "Infinity",
            "infin",
            "NaN",
            "-nan",
            "nan(1)",
            "0x1p3",
            "0x10",
            "1e",
            "1e+",
            "1e-",
            "e5",
            ".",
            "-",
            "+",
            "+-1",
            "-+1",
            "--1",
            "1..2",
            "1.2.3",
            "1_000",
            "1,5",
            "0.0x1",
            "1 2",
            " 1 ",
            "\t-0.5\n",
            "\u{a0}1.5\u{2003}",
            "1.5\u{a0}",
            "١",
            "1e5x",
        ];
        for c in cases {
            same(c);
        }
        assert_eq!(parse_f64(" -0.00119 ").unwrap().to_bits(), (-0.00119f64).to_bits());
        assert!(matches!(parse_f64("inf"), Err(ErrorKind::NonFiniteValue { .. })));
        assert!(matches!(parse_f64("1e"), Err(ErrorKind::InvalidNumber { .. })));
    }

    #[test]
    fn readings_give_the_index_and_offset_of_the_first_bad_one() {
        same("-0.00119 -0.00391\n\t+0.00461 ");
        same("1 2 x 4");
        same("1 2 1e400 4");
        same("1\u{a0} 2");
        same("1\u{a0}2 3");
        same("\u{2003}1 2");
        same("1\u{c}2\r3");
        same("");
        same("   \n ");
        assert_eq!(our_readings("1 2 x"), Err("2 4 InvalidNumber { text: \"x\" }".into()));
    }

    #[test]
    fn plain_decimals_read_as_str_parse_reads_them() {
        // Every reading of the files' form (five decimals, signed or not)
        // within ±2 mm, bit for bit, through both readers.
        let mut text = String::new();
        for v in -200_000i32..=200_000 {
            let (a, b) = (v.unsigned_abs() / 100_000, v.unsigned_abs() % 100_000);
            let sign = ["-", "+", ""][(v.rem_euclid(3)) as usize];
            let t = if v < 0 { format!("-{a}.{b:05}") } else { format!("{sign}{a}.{b:05}") };
            assert_eq!(
                plain_decimal(t.as_bytes()).map(|(v, n)| (v.to_bits(), n)),
                Some((t.parse::<f64>().unwrap().to_bits(), t.len())),
                "{t}"
            );
            let spaced = format!("{t} ");
            let word = word_decimal(spaced.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            assert_eq!(
                word,
                plain_decimal(spaced.as_bytes()).map(|(v, n)| (v.to_bits(), n)),
                "{t}"
            );
            // The readings' own form: one word after the sign.
            assert!(t.trim_start_matches(['-', '+']).len() > 7 || word.is_some(), "{t}");
            text.push_str(&t);
            text.push(' ');
        }
        assert_eq!(our_readings(&text), reference_readings(&text));
        // At the fast path's limits (2⁵³, 19 digits, 22 decimals) and past them.
        for t in [
            "9007199254740992",
            "9007199254740993",
            "900719925474099.3",
            "0.9007199254740993",
            "-0.0000000000000000000001",
            "0.00000000000000000000001",
            "1234567890123456789",
            "12345678901234567890",
            "0000000000000000000001",
            "-0.00000",
            "+.5",
            "5.",
            "-.",
        ] {
            same(t);
        }
        // (2⁵³ + 1 is not exact in f64: the fast path leaves it.)
        assert_eq!(plain_decimal(b"9007199254740993"), None);
        assert_eq!(plain_decimal(b"1.5e3"), None);
        assert_eq!(plain_decimal(b"1.5 2"), Some((1.5, 3)));
    }

    /// Decimal text near the grammar: signs, digits, points, exponents, and
    /// now and then a character that does not belong.
    fn decimal() -> impl Strategy<Value = String> {
        let sign = prop::sample::select(vec!["", "", "-", "+", "+-", "--"]);
        let digits = "[0-9]{0,25}";
        let point = prop::sample::select(vec!["", ".", ".", ".."]);
        let exponent = prop_oneof![
            Just(String::new()),
            ("[eE]", prop::sample::select(vec!["", "-", "+"]), "[0-9]{0,4}")
                .prop_map(|(e, s, d)| format!("{e}{s}{d}")),
            (-420i32..420).prop_map(|e| format!("e{e}")),
        ];
        let junk = prop::sample::select(vec!["", "", "", "", " ", "x", "_", "\u{a0}", "\t", "é"]);
        (sign, digits, point, digits, exponent, junk, any::<prop::sample::Index>()).prop_map(
            |(s, a, p, b, e, j, at)| {
                let mut t = format!("{s}{a}{p}{b}{e}");
                let i = at.index(t.len() + 1);
                t.insert_str(i, j);
                t
            },
        )
    }

    /// A reading of the files' kind (a sign or none, a few digits with a
    /// point or none, a separator, the next reading's start), now and then
    /// with one byte replaced by another that may or may not belong.
    fn reading() -> impl Strategy<Value = Vec<u8>> {
        let sign = prop::sample::select(vec!["", "", "-", "+"]);
        let point = prop::sample::select(vec!["", ".", ".", "."]);
        let sep = prop::sample::select(vec![" ", " ", "\n", "\t", "x", ""]);
        let swap = prop::sample::select(b"0123456789.-+ \tx\x80".to_vec());
        (sign, "[0-9]{0,4}", point, "[0-9]{0,6}", sep, "[-0-9 ]{0,3}", any::<prop::sample::Index>())
            .prop_flat_map(move |(s, a, p, b, e, after, at)| {
                let text = format!("{s}{a}{p}{b}{e}{after}").into_bytes();
                (Just(text), Just(at), prop::option::weighted(0.3, swap.clone()))
            })
            .prop_map(|(mut text, at, swap)| {
                if let Some(c) = swap
                    && !text.is_empty()
                {
                    let i = at.index(text.len());
                    text[i] = c;
                }
                text
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]

        #[test]
        fn numbers_read_as_str_parse_reads_them(text in decimal()) {
            prop_assert_eq!(ours(&text), reference(&text), "{:?}", text);
        }

        #[test]
        fn a_word_at_a_time_reads_what_the_plain_reader_reads(
            bytes in prop::collection::vec(
                prop::sample::select(b"0123456789.-+ \t\nxe\x80\xff0011223344".to_vec()),
                0..14,
            ),
        ) {
            let bits = |r: Option<(f64, usize)>| r.map(|(v, n)| (v.to_bits(), n));
            let word = bits(word_decimal(&bytes));
            prop_assert!(word.is_none() || word == bits(plain_decimal(&bytes)), "{:?}", bytes);
        }

        #[test]
        fn another_readings_layout_reads_what_the_plain_reader_reads(
            (first, next) in (reading(), reading()),
        ) {
            // The layout of one text, kept, and checked against another
            // (in the readings, the next reading).
            let bits = |r: Option<(f64, usize)>| r.map(|(v, n)| (v.to_bits(), n));
            if let Some(layout) = Layout::of(&first) {
                let read = bits(layout.read(&next));
                prop_assert!(read.is_none() || read == bits(plain_decimal(&next)), "{:?} {:?}", first, next);
                prop_assert_eq!(bits(layout.read(&first)), bits(plain_decimal(&first)), "{:?}", first);
            }
        }

        #[test]
        fn random_f64_text_reads_back_bit_for_bit(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            let texts = [format!("{v}"), format!("{v:e}"), format!("{v:.30e}"), format!("{v:.3e}")];
            for text in texts {
                prop_assert_eq!(ours(&text), reference(&text), "{:?}", text);
            }
        }

        #[test]
        fn readings_read_as_split_and_str_parse_read_them(
            tokens in prop::collection::vec(
                prop_oneof![
                    3 => any::<f64>().prop_map(|v| format!("{v}")),
                    3 => (-99_999i32..99_999).prop_map(|v| format!("{:+.5}", f64::from(v) / 1e5)),
                    1 => decimal(),
                ],
                0..12,
            ),
            seps in prop::collection::vec(
                prop::sample::select(vec![" ", " ", "  ", "\n", "\r\n", "\t", "\u{c}", "\u{a0}"]),
                12,
            ),
        ) {
            let mut text = String::new();
            for (t, s) in tokens.iter().zip(&seps) {
                text.push_str(t);
                text.push_str(s);
            }
            prop_assert_eq!(our_readings(&text), reference_readings(&text), "{:?}", text);
        }
    }
}
