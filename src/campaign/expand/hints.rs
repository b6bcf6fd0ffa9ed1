//! "Did you mean" hints for misspelt keys and forms.

/// Edit distance, for "did you mean" hints.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (row[j + 1] + 1).min(row[j] + 1).min(prev + usize::from(ca != *cb));
            prev = cur;
        }
    }
    row[b.len()]
}

/// " (did you mean `c`?)" for the candidate nearest `name`, when one is close enough; else empty.
pub(super) fn suggestion<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let best = candidates
        .into_iter()
        .map(|c| (distance(name, c), !(c.starts_with(name) || name.starts_with(c)), c))
        .filter(|(d, _, c)| *d <= 2.max(c.len() / 4))
        .min();
    match best {
        Some((_, _, c)) => format!(" (did you mean `{c}`?)"),
        None => String::new(),
    }
}
