//! Text from files and flags made safe to print: control bytes escaped (a bad
//! file cannot move the cursor or recolour the terminal) and long values cut.

/// Longest value shown whole, in characters.
pub const MAX_SHOWN: usize = 120;

/// `s` with control characters escaped (`\u{1b}`, `\n`, …) and, when longer
/// than [`MAX_SHOWN`] characters, cut with the full length noted.
pub fn shorten(s: &str) -> String {
    let n = s.chars().count();
    let mut out = String::new();
    for c in s.chars().take(MAX_SHOWN) {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if n > MAX_SHOWN {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

/// [`escape_controls`] of `s`, cut after `max` characters (with the full length noted).
pub fn cut(s: &str, max: usize) -> String {
    let n = s.chars().count();
    let mut out = escape_controls(&s.chars().take(max).collect::<String>());
    if n > max {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

/// Every control character of `s` escaped, except line feeds and tabs (for
/// whole multi-line messages); long lines are left as they are.
pub fn escape_controls(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() && c != '\n' && c != '\t' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_bytes_are_escaped_and_long_text_cut() {
        assert_eq!(shorten("a\u{1b}[31mb\n"), "a\\u{1b}[31mb\\n");
        let long = "x".repeat(2_000_000);
        let s = shorten(&long);
        assert!(s.len() < 200 && s.ends_with("(2000000 characters)"), "{s}");
        assert_eq!(escape_controls("l1\n\u{7}l2"), "l1\n\\u{7}l2");
    }
}
