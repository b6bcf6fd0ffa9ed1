//! The axes of a block: lists, `logspace` / `linspace` ranges, `[block.grid]` /
//! `[block.zip]` tables and explicit `points`, each value located at its key.

use super::*;

impl Reader<'_> {
    /// The values of one axis, as settings located at the axis key.
    pub(super) fn axis(&self, key: &Key, v: &Raw) -> R<Vec<Setting>> {
        self.param_name(key, v, "simulation parameters")?;
        if kind(&key.name) == Kind::Other {
            return Err(self.invalid(
                &key.span,
                &key.name,
                v,
                format!(
                    "`{}` takes text and cannot be an axis (or a `points` entry); set it in [base] or in a block, \
                     one block per value",
                    key.name
                ),
            ));
        }
        if key.name == "threads" {
            return Err(self.invalid(
                &key.span,
                "threads",
                v,
                "`threads` does not change the physics, so it cannot be an axis; set it in [base] or the block",
            ));
        }
        let at = |value| Setting { key: key.name.clone(), value, span: key.span.clone() };
        match v {
            Raw::Int(_) | Raw::Float(_) | Raw::Bool(_) => Ok(vec![at(self.scalar(key, &key.name, v, "")?)]),
            Raw::Array(items) => {
                if items.is_empty() {
                    return Err(self.invalid(&key.span, &key.name, v, "empty axis: an axis needs at least one value"));
                }
                items.iter().map(|item| Ok(at(self.scalar(key, &key.name, item, "")?))).collect()
            }
            Raw::Table(entries) => {
                let [(form, args)] = entries.as_slice() else {
                    return Err(self.invalid(&key.span, &key.name, v, AXIS_FORMS));
                };
                let values = self.range(key, form, args)?;
                let int = matches!(kind(&key.name), Kind::Integer | Kind::Unsigned);
                values
                    .into_iter()
                    .map(|x| {
                        let s = if int { Scalar::Int(x.round() as i64) } else { Scalar::Float(x) };
                        if !accepts(&key.name, s.json()) {
                            return Err(self.invalid(
                                &form.span,
                                &key.name,
                                s,
                                format!("generated value is not {}", kind(&key.name).describe()),
                            ));
                        }
                        Ok(at(s))
                    })
                    .collect()
            }
            _ => Err(self.invalid(&key.span, &key.name, v, format!("wrong type: {AXIS_FORMS}"))),
        }
    }

    /// `logspace = [a, b, n]` → 10^a … 10^b in n values; `linspace = [a, b, n]` → a … b.
    pub(super) fn range(&self, axis: &Key, form: &Key, args: &Raw) -> R<Vec<f64>> {
        let name = format!("{}.{}", axis.name, form.name);
        let log = match form.name.as_str() {
            "logspace" => true,
            "linspace" => false,
            _ => {
                let hint = match form.name.get(..3) {
                    Some("log") => " (did you mean `logspace`?)".to_owned(),
                    Some("lin") => " (did you mean `linspace`?)".to_owned(),
                    _ => suggestion(&form.name, ["logspace", "linspace"]),
                };
                return Err(self.invalid(&form.span, &name, args, format!("unknown range{hint}: {AXIS_FORMS}")));
            }
        };
        let shape = format!(
            "`{} = [from, to, count]` with from, to numbers and count an integer in [1, {MAX_RANGE_COUNT}]",
            form.name
        );
        let Raw::Array(items) = args else {
            return Err(self.invalid(&form.span, &name, args, format!("wrong type: expected {shape}")));
        };
        let num = |r: &Raw| match r {
            Raw::Int(i) => Some(*i as f64),
            Raw::Float(x) if x.is_finite() => Some(*x),
            _ => None,
        };
        let (a, b, n) = match items.as_slice() {
            [a, b, n] => match (num(a), num(b), n) {
                (Some(a), Some(b), Raw::Int(n)) => (a, b, *n),
                _ => return Err(self.invalid(&form.span, &name, args, format!("expected {shape}"))),
            },
            _ => return Err(self.invalid(&form.span, &name, args, format!("expected {shape}"))),
        };
        if !(1..=MAX_RANGE_COUNT).contains(&n) {
            return Err(self.invalid(
                &form.span,
                &name,
                args,
                format!("the count (third number) must be an integer in [1, {MAX_RANGE_COUNT}]"),
            ));
        }
        if log && (a.abs() > 300.0 || b.abs() > 300.0) {
            return Err(self.invalid(&form.span, &name, args, "logspace takes exponents of 10, in [-300, 300]"));
        }
        let values = (0..n)
            .map(|i| {
                let t = if n == 1 { a } else { a + (b - a) * (i as f64) / ((n - 1) as f64) };
                round_sig(if log { 10f64.powf(round_sig(t)) } else { t })
            })
            .collect();
        Ok(values)
    }

    pub(super) fn axes_table(&self, key: &Key, v: &Raw) -> R<Vec<(Key, Vec<Setting>)>> {
        let Raw::Table(entries) = v else {
            return Err(self.wrong_type(
                key,
                v,
                &format!("a table of axes, e.g. `[block.{}]` with `mu_m = [0, 0.5]`", key.name),
            ));
        };
        if entries.is_empty() {
            return Err(self.invalid(&key.span, &key.name, v, format!("empty `{}`: give at least one axis", key.name)));
        }
        entries.iter().map(|(k, a)| Ok((k.clone(), self.axis(k, a)?))).collect()
    }

    pub(super) fn points(&self, key: &Key, v: &Raw) -> R<Factor> {
        let Raw::Array(items) = v else {
            return Err(self.wrong_type(key, v, "a list of tables, e.g. `points = [{ iv = 0.01, mu_m = 0.4 }]`"));
        };
        if items.is_empty() {
            return Err(self.invalid(&key.span, "points", v, "empty `points`: give at least one point"));
        }
        items
            .iter()
            .map(|item| {
                let Raw::Table(entries) = item else {
                    return Err(self.wrong_type(
                        key,
                        item,
                        "a table such as `{ iv = 0.01, mu_m = 0.4 }` for each point",
                    ));
                };
                if entries.is_empty() {
                    return Err(self.invalid(&key.span, "points", item, "a point needs at least one `key = value`"));
                }
                entries
                    .iter()
                    .map(|(k, x)| {
                        let mut s = self.axis(k, x)?;
                        if s.len() != 1 {
                            return Err(self.invalid(
                                &k.span,
                                &k.name,
                                x,
                                "a point gives one value per key; use `grid` or `zip` for lists",
                            ));
                        }
                        Ok(s.remove(0))
                    })
                    .collect()
            })
            .collect()
    }
}
