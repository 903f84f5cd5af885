//! Text from files made safe to print: control characters escaped (a
//! machine name cannot clear the screen or move the cursor), and CSV cells
//! that a spreadsheet would run as a formula neutralised, as the OWASP
//! guidance on CSV injection says.

use std::borrow::Cow;
use std::fmt::Write;

/// True for a character that must not reach a terminal as it is: C0 and C1
/// controls, DEL, and the bidirectional overrides and isolates that can
/// make a line read other than it is.
fn unsafe_char(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// The text with every unsafe character escaped: `\n`, `\r`, `\t` as
/// such, others as `\u{1b}`. Text without one is returned as it is.
pub(crate) fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(unsafe_char) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if unsafe_char(c) => {
                let _ = write!(out, "\\u{{{:x}}}", c as u32);
            }
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// A text cell for a CSV file: printable, and prefixed with `'` when it
/// starts with a character a spreadsheet reads as a formula (`=`, `+`,
/// `-`, `@`, tab, carriage return).
pub(crate) fn csv_cell(s: &str) -> String {
    let p = printable(s);
    match s.chars().next() {
        Some('=' | '+' | '-' | '@' | '\t' | '\r') => format!("'{p}"),
        _ => p.into_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_plain_text_is_kept() {
        assert!(matches!(printable("Mill 3 — 度"), Cow::Borrowed("Mill 3 — 度")));
        assert_eq!(printable("\u{1b}[2Jgone"), "\\u{1b}[2Jgone");
        assert_eq!(printable("a\nb\tc\r"), "a\\nb\\tc\\r");
        assert_eq!(printable("\u{9b}31m\u{7f}"), "\\u{9b}31m\\u{7f}");
        assert_eq!(printable("abc\u{202e}fed"), "abc\\u{202e}fed");
    }

    #[test]
    fn formula_cells_are_neutralised() {
        assert_eq!(csv_cell("=HYPERLINK(\"x\")"), "'=HYPERLINK(\"x\")");
        assert_eq!(csv_cell("+1"), "'+1");
        assert_eq!(csv_cell("-cmd"), "'-cmd");
        assert_eq!(csv_cell("@SUM(A1)"), "'@SUM(A1)");
        assert_eq!(csv_cell("\tx"), "'\\tx");
        assert_eq!(csv_cell("Mill = 3"), "Mill = 3");
        assert_eq!(csv_cell(""), "");
    }
}
