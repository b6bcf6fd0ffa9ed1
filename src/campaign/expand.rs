//! Reading a campaign tree: checking every key, expanding the blocks into points.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Display;
use std::path::Path;

use sim_core::{ParamError, Params};

use super::error::{line_col, CampaignError};
use super::key::{display_f64, point_key, seed_from_key};
use super::raw::{self, Key, Raw, Span};
use super::{Campaign, Point, Settings, WarmFrom, FORMAT_VERSION};

mod axes;
mod chain;
mod hints;
mod values;

use hints::suggestion;
use values::{accepts, kind, param_keys, settable, text_value, Kind, Scalar};

/// Most points one campaign may expand to (a typo in a count should not eat memory).
const MAX_POINTS: usize = 1_000_000;
/// Most values one range axis may generate.
const MAX_RANGE_COUNT: i64 = 10_000;
/// Significant digits kept by `logspace` / `linspace`, so that generated values
/// (hence keys) do not depend on the platform's `powf` in the last ulp, and read
/// as written: `linspace = [0.1, 0.3, 3]` gives 0.2, not 0.20000000000000004.
const RANGE_DIGITS: usize = 12;

const TOP_KEYS: &str =
    "version, name, description, max_attempts, checkpoint_minutes, replicas, warm_start, [cluster], [base], [[block]]";
const CLUSTER_KEYS: &str = "checkpoint_dir, partition, time_minutes, cpus_per_task, max_concurrent, pack_minutes";
const BLOCK_KEYS: &str = "name, description, replicas, warm_start, grid, zip, points, or a simulation parameter";
const WARM_FORMS: &str = "`false`, `true` (from the next lower I_v), `\"from_higher_iv\"` or `\"from_lower_iv\"`";
const AXIS_FORMS: &str = "an axis is a number, a list `[a, b, …]`, `{ logspace = [from_exponent, to_exponent, count] }` or `{ linspace = [from, to, count] }`";

/// One `key = value` of simulation parameters, with where it was written.
#[derive(Clone, Debug)]
struct Setting {
    key: String,
    value: Scalar,
    span: Span,
}

/// A factor of a block's product: the list of assignments it contributes.
type Factor = Vec<Vec<Setting>>;

struct Block {
    name: String,
    /// Where the block is (its `name` key, or its first key).
    loc: Span,
    replicas: u32,
    /// `warm_start` of the block (or the file's default): chain its points along `iv`.
    warm: Option<WarmFrom>,
    /// Where `warm_start` was set (the block's key, else the top-level one).
    warm_at: Option<Span>,
    overrides: Vec<Setting>,
    factors: Vec<Factor>,
}

/// Rounds to [`RANGE_DIGITS`] significant digits.
fn round_sig(x: f64) -> f64 {
    let s = format!("{:.*e}", RANGE_DIGITS - 1, x);
    s.parse().unwrap_or(x)
}

fn valid_name(s: &str) -> bool {
    !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || "_-.+".contains(c))
}

fn coords_text(settings: &[&Setting]) -> String {
    settings.iter().map(|s| format!("{} = {}", s.key, s.value)).collect::<Vec<_>>().join(", ")
}

pub(crate) struct Reader<'a> {
    file: String,
    text: &'a str,
    params: Vec<String>,
}

type R<T> = Result<T, CampaignError>;

impl<'a> Reader<'a> {
    pub(crate) fn new(text: &'a str, path: &Path) -> Self {
        Reader { file: path.display().to_string(), text, params: param_keys() }
    }

    fn line(&self, span: &Span) -> usize {
        line_col(self.text, span.start).0
    }

    fn invalid(&self, span: &Span, key: &str, value: impl Display, allowed: impl Into<String>) -> CampaignError {
        self.invalid_in(span, key, value, allowed, String::new())
    }

    fn invalid_in(
        &self,
        span: &Span,
        key: &str,
        value: impl Display,
        allowed: impl Into<String>,
        context: String,
    ) -> CampaignError {
        let (line, column) = line_col(self.text, span.start);
        CampaignError::Invalid {
            file: self.file.clone(),
            line,
            column,
            key: crate::text::shorten(key),
            value: crate::text::shorten(&value.to_string()),
            // Long enough for the list of allowed keys; a message echoing a huge value is cut.
            allowed: crate::text::cut(&allowed.into(), 1_000),
            context,
        }
    }

    fn wrong_type(&self, key: &Key, v: &Raw, expected: &str) -> CampaignError {
        self.invalid(&key.span, &key.name, v, format!("wrong type: expected {expected}, found {}", v.type_name()))
    }

    fn syntax(&self, e: toml::de::Error) -> CampaignError {
        let (line, column) = line_col(self.text, e.span().map_or(0, |s| s.start));
        let mut message = e.message().trim().to_owned();
        if message.contains("$__toml_private_datetime") {
            // A date parsed fine but has no place in a campaign (no key takes one).
            message = "a date or time is not a valid value in a campaign file".to_owned();
        }
        CampaignError::Syntax { file: self.file.clone(), line, column, message }
    }

    fn int_in(&self, key: &Key, v: &Raw, lo: i64, hi: i64) -> R<i64> {
        match v {
            Raw::Int(i) if (lo..=hi).contains(i) => Ok(*i),
            Raw::Int(_) => Err(self.invalid(&key.span, &key.name, v, format!("must be an integer in [{lo}, {hi}]"))),
            _ => Err(self.wrong_type(key, v, &format!("an integer in [{lo}, {hi}]"))),
        }
    }

    fn minutes(&self, key: &Key, v: &Raw, hi: f64) -> R<f64> {
        let m = match v {
            Raw::Int(i) => *i as f64,
            Raw::Float(x) => *x,
            _ => return Err(self.wrong_type(key, v, &format!("a number of minutes in (0, {hi}]"))),
        };
        if !(m > 0.0 && m <= hi) {
            return Err(self.invalid(&key.span, &key.name, v, format!("must be a number of minutes in (0, {hi}]")));
        }
        Ok(m)
    }

    /// The `[cluster]` table.
    fn cluster(&self, k: &Key, v: &Raw) -> R<super::Cluster> {
        let Raw::Table(entries) = v else {
            return Err(self.wrong_type(k, v, "a table `[cluster]`"));
        };
        let mut c = super::Cluster::default();
        for (ck, cv) in entries {
            match ck.name.as_str() {
                "checkpoint_dir" => {
                    let d = self.string(ck, cv)?;
                    if d.is_empty() {
                        return Err(self.invalid(&ck.span, "checkpoint_dir", cv, "must be a directory path"));
                    }
                    let d = std::path::PathBuf::from(d);
                    c.checkpoint_dir =
                        Some(match std::path::Path::new(&self.file).parent().filter(|p| !p.as_os_str().is_empty()) {
                            Some(dir) if d.is_relative() => dir.join(d),
                            _ => d,
                        });
                }
                "partition" => {
                    let p = self.string(ck, cv)?;
                    if p.is_empty() || p.contains(char::is_whitespace) {
                        return Err(self.invalid(&ck.span, "partition", cv, "must be a Slurm partition name"));
                    }
                    c.partition = Some(p);
                }
                "time_minutes" => c.time_minutes = Some(self.minutes(ck, cv, 525_600.0)?),
                "pack_minutes" => c.pack_minutes = Some(self.minutes(ck, cv, 525_600.0)?),
                "cpus_per_task" => c.cpus_per_task = Some(self.int_in(ck, cv, 1, 1024)? as u32),
                "max_concurrent" => c.max_concurrent = Some(self.int_in(ck, cv, 1, 100_000)? as u32),
                other => {
                    return Err(self.invalid(
                        &ck.span,
                        other,
                        cv,
                        format!(
                            "unknown key{}; allowed in [cluster]: {CLUSTER_KEYS}",
                            suggestion(other, CLUSTER_KEYS.split(", "))
                        ),
                    ))
                }
            }
        }
        Ok(c)
    }

    fn string(&self, key: &Key, v: &Raw) -> R<String> {
        match v {
            Raw::Str(s) => Ok(s.clone()),
            _ => Err(self.wrong_type(key, v, "a string")),
        }
    }

    fn name(&self, key: &Key, v: &Raw) -> R<String> {
        let s = self.string(key, v)?;
        if valid_name(&s) {
            Ok(s)
        } else {
            Err(self.invalid(&key.span, &key.name, v, "must be 1–64 characters of letters, digits, `_`, `-`, `.`, `+`"))
        }
    }

    /// A number as a scalar: finite, and of the kind `Params` takes for `key`.
    fn scalar(&self, key: &Key, param: &str, v: &Raw, hint: &str) -> R<Scalar> {
        let s = match v {
            Raw::Int(i) => Scalar::Int(*i),
            Raw::Float(x) if x.is_finite() => Scalar::Float(*x),
            Raw::Float(_) => return Err(self.invalid(&key.span, param, v, "must be a finite number")),
            Raw::Bool(b) => Scalar::Bool(*b),
            _ => return Err(self.wrong_type_param(key, param, v, hint)),
        };
        if accepts(param, s.json()) {
            Ok(s)
        } else {
            Err(self.wrong_type_param(key, param, v, hint))
        }
    }

    fn wrong_type_param(&self, key: &Key, param: &str, v: &Raw, hint: &str) -> CampaignError {
        let k = kind(param);
        let mut allowed = format!("wrong type: expected {}, found {}", k.describe(), v.type_name());
        if matches!(v, Raw::Array(_) | Raw::Table(_)) {
            allowed.push_str(hint);
        }
        self.invalid(&key.span, param, v, allowed)
    }

    /// Checks that `key` names a simulation parameter that a file may set.
    fn param_name(&self, key: &Key, v: &Raw, allowed_here: &str) -> R<()> {
        if key.name == "seed" {
            return Err(self.invalid(
                &key.span,
                "seed",
                v,
                "seeds derive from each point's key and replica; remove `seed` and use `replicas` for more seeds",
            ));
        }
        if !self.params.contains(&key.name) {
            let hint = suggestion(&key.name, self.params.iter().map(String::as_str));
            return Err(self.invalid(
                &key.span,
                &key.name,
                v,
                format!("unknown key{hint}; allowed here: {allowed_here} ({})", settable(&self.params)),
            ));
        }
        Ok(())
    }

    /// A `key = value` override (in `[base]` or a block).
    fn setting(&self, key: &Key, v: &Raw, allowed_here: &str) -> R<Setting> {
        self.param_name(key, v, allowed_here)?;
        if let (Raw::Str(text), Kind::Other) = (v, kind(&key.name)) {
            return match text_value(&key.name, text) {
                Ok(value) => Ok(Setting { key: key.name.clone(), value, span: key.span.clone() }),
                Err(allowed) => Err(self.invalid(&key.span, &key.name, v, allowed)),
            };
        }
        let value = self.scalar(
            key,
            &key.name,
            v,
            "; an override takes one value: put lists under `grid`, `zip` or `points` of a [[block]]",
        )?;
        Ok(Setting { key: key.name.clone(), value, span: key.span.clone() })
    }

    /// `warm_start = false | true | "from_higher_iv" | "from_lower_iv"`.
    fn warm(&self, key: &Key, v: &Raw) -> R<Option<WarmFrom>> {
        match v {
            Raw::Bool(false) => Ok(None),
            Raw::Bool(true) => Ok(Some(WarmFrom::default())),
            Raw::Str(s) if s == "from_higher_iv" => Ok(Some(WarmFrom::HigherIv)),
            Raw::Str(s) if s == "from_lower_iv" => Ok(Some(WarmFrom::LowerIv)),
            Raw::Str(_) => Err(self.invalid(&key.span, &key.name, v, format!("must be {WARM_FORMS}"))),
            _ => Err(self.wrong_type(key, v, WARM_FORMS)),
        }
    }

    fn block(&self, v: &Raw, block_key: &Key, replicas: u32, warm: (Option<WarmFrom>, Option<Span>)) -> R<Block> {
        let Raw::Table(entries) = v else {
            return Err(self.wrong_type(block_key, v, "a table: write each block as `[[block]]`"));
        };
        let loc = entries
            .iter()
            .find(|(k, _)| k.name == "name")
            .or(entries.first())
            .map_or(block_key.span.clone(), |(k, _)| k.span.clone());
        let mut block = Block {
            name: String::new(),
            loc,
            replicas,
            warm: warm.0,
            warm_at: warm.1,
            overrides: Vec::new(),
            factors: Vec::new(),
        };
        let mut name = None;
        // Which factor set each axis, to refuse an axis given twice.
        let mut axis_at: HashMap<String, Span> = HashMap::new();
        let mut claim = |s: &Setting, this: &Self| -> R<()> {
            if let Some(prev) = axis_at.get(&s.key) {
                return Err(this.invalid(
                    &s.span,
                    &s.key,
                    &s.value,
                    format!("`{}` is already an axis of this block (line {})", s.key, this.line(prev)),
                ));
            }
            axis_at.insert(s.key.clone(), s.span.clone());
            Ok(())
        };
        for (k, x) in entries {
            match k.name.as_str() {
                "name" => name = Some(self.name(k, x)?),
                "description" => {
                    self.string(k, x)?;
                }
                "replicas" => block.replicas = self.int_in(k, x, 1, 1000)? as u32,
                "warm_start" => {
                    block.warm = self.warm(k, x)?;
                    block.warm_at = Some(k.span.clone());
                }
                "grid" => {
                    for (_, values) in self.axes_table(k, x)? {
                        claim(&values[0], self)?;
                        block.factors.push(values.into_iter().map(|s| vec![s]).collect());
                    }
                }
                "zip" => {
                    let axes = self.axes_table(k, x)?;
                    let (first, n) = (&axes[0].0, axes[0].1.len());
                    for (ak, values) in &axes {
                        if values.len() != n {
                            return Err(self.invalid(
                                &ak.span,
                                &ak.name,
                                format!("{} values", values.len()),
                                format!(
                                    "zip axes must have equal lengths: `{}` (line {}) has {n} values",
                                    first.name,
                                    self.line(&first.span)
                                ),
                            ));
                        }
                        if let Some(s) = values.first() {
                            claim(s, self)?;
                        }
                    }
                    block
                        .factors
                        .push((0..n).map(|i| axes.iter().map(|(_, vals)| vals[i].clone()).collect()).collect());
                }
                "points" => {
                    let pts = self.points(k, x)?;
                    // A key may appear in many points of the list: claim it once.
                    let mut firsts: Vec<&Setting> = Vec::new();
                    for s in pts.iter().flatten() {
                        if !firsts.iter().any(|f| f.key == s.key) {
                            firsts.push(s);
                        }
                    }
                    for s in firsts {
                        claim(s, self)?;
                    }
                    block.factors.push(pts);
                }
                _ => {
                    let s = self.setting(k, x, BLOCK_KEYS).map_err(|e| self.block_unknown(e, k, x))?;
                    block.overrides.push(s);
                }
            }
        }
        block.name = match name {
            Some(n) => n,
            None => {
                return Err(self.invalid(
                    &block.loc,
                    "name",
                    "(missing)",
                    "every [[block]] needs a `name` (e.g. `name = \"main\"`)",
                ))
            }
        };
        Ok(block)
    }

    /// Rewords an unknown-parameter error in a block to list the block keys too.
    fn block_unknown(&self, e: CampaignError, k: &Key, x: &Raw) -> CampaignError {
        if self.params.contains(&k.name) || k.name == "seed" {
            return e;
        }
        let hint = suggestion(
            &k.name,
            ["name", "description", "replicas", "warm_start", "grid", "zip", "points"]
                .into_iter()
                .chain(self.params.iter().map(String::as_str)),
        );
        self.invalid(
            &k.span,
            &k.name,
            x,
            format!("unknown key in a [[block]]{hint}; allowed: {BLOCK_KEYS} ({})", settable(&self.params)),
        )
    }

    /// Checks a TOML job file of `sweep run` (a table of parameters and an
    /// optional `[raw]` table) as a campaign's `[base]` is checked: each key a
    /// parameter (with "did you mean"), of its type, one value.
    pub(crate) fn check_job(&self) -> R<()> {
        let top = raw::parse(self.text).map_err(|e| self.syntax(e))?;
        for (k, v) in &top {
            if k.name != "raw" {
                self.setting(k, v, "job parameters (and a `[raw]` table of SI inputs)")?;
            }
        }
        Ok(())
    }

    /// A `Params::validate` error of a job file, located at the key that set the value.
    pub(crate) fn job_error(&self, e: ParamError) -> CampaignError {
        let span = raw::parse(self.text)
            .ok()
            .and_then(|top| top.iter().find(|(k, _)| k.name == e.key).map(|(k, _)| k.span.clone()));
        match span {
            Some(span) => self.invalid(&span, &e.key, &e.value, e.allowed),
            None => self.invalid(&(0..0), &e.key, format!("{} (default or --set)", e.value), e.allowed),
        }
    }

    pub(crate) fn read(&self) -> R<Campaign> {
        let top = raw::parse(self.text).map_err(|e| self.syntax(e))?;
        let start = 0..0;
        let find = |name: &str| top.iter().find(|(k, _)| k.name == name);
        // A required key that is missing but misspelt is reported as the misspelt key.
        let misspelt = |wanted: &str| {
            top.iter()
                .find(|(k, _)| k.name != wanted && !suggestion(&k.name, [wanted]).is_empty() && find(wanted).is_none())
        };
        for wanted in ["version", "name"] {
            if let Some((k, v)) = misspelt(wanted) {
                return Err(self.invalid(
                    &k.span,
                    &k.name,
                    v,
                    format!("unknown key (did you mean `{wanted}`?); `{wanted}` is required"),
                ));
            }
        }

        let version = match find("version") {
            None => {
                return Err(self.invalid(
                    &start,
                    "version",
                    "(missing)",
                    format!("required: the campaign format version, `version = {FORMAT_VERSION}`"),
                ))
            }
            Some((k, v)) => match v {
                Raw::Int(i) if *i == i64::from(FORMAT_VERSION) => FORMAT_VERSION,
                Raw::Int(_) => {
                    return Err(self.invalid(
                        &k.span,
                        "version",
                        v,
                        format!("unsupported format version: this sweep reads `version = {FORMAT_VERSION}`"),
                    ))
                }
                _ => return Err(self.wrong_type(k, v, &format!("the integer {FORMAT_VERSION}"))),
            },
        };
        let name = match find("name") {
            None => {
                return Err(self.invalid(
                    &start,
                    "name",
                    "(missing)",
                    "required: the campaign name, e.g. `name = \"paper\"`",
                ))
            }
            Some((k, v)) => self.name(k, v)?,
        };

        let mut settings = Settings::default();
        let mut replicas = 1u32;
        let mut warm: (Option<WarmFrom>, Option<Span>) = (None, None);
        let mut base = Vec::new();
        let mut block_raws: Vec<(&Key, &Raw)> = Vec::new();
        for (k, v) in &top {
            match k.name.as_str() {
                "version" | "name" => {}
                "description" => {
                    self.string(k, v)?;
                }
                "max_attempts" => settings.max_attempts = self.int_in(k, v, 1, 100)? as u32,
                "checkpoint_minutes" => {
                    let m = match v {
                        Raw::Int(i) => *i as f64,
                        Raw::Float(x) => *x,
                        _ => return Err(self.wrong_type(k, v, "a number of minutes in (0, 1440]")),
                    };
                    if !(m > 0.0 && m <= 1440.0) {
                        return Err(self.invalid(&k.span, &k.name, v, "must be a number of minutes in (0, 1440]"));
                    }
                    settings.checkpoint_minutes = m;
                }
                "replicas" => replicas = self.int_in(k, v, 1, 1000)? as u32,
                "warm_start" => warm = (self.warm(k, v)?, Some(k.span.clone())),
                "cluster" => settings.cluster = self.cluster(k, v)?,
                "base" => {
                    let Raw::Table(entries) = v else {
                        return Err(self.wrong_type(k, v, "a table `[base]` of simulation parameters"));
                    };
                    for (pk, pv) in entries {
                        base.push(self.setting(pk, pv, "simulation parameters")?);
                    }
                }
                "block" => match v {
                    Raw::Array(items) => block_raws.extend(items.iter().map(|b| (k, b))),
                    _ => {
                        return Err(self.invalid(
                            &k.span,
                            "block",
                            v,
                            format!(
                                "wrong type: found {}; write each block as `[[block]]` (an array of tables)",
                                v.type_name()
                            ),
                        ))
                    }
                },
                other => {
                    let mut allowed = format!(
                        "unknown key{}",
                        suggestion(other, TOP_KEYS.split(", ").map(|s| s.trim_matches(['[', ']'])))
                    );
                    if self.params.iter().any(|p| p == other) {
                        allowed.push_str("; simulation parameters go in [base] or in a [[block]]");
                    }
                    allowed.push_str(&format!("; allowed at the top level: {TOP_KEYS}"));
                    return Err(self.invalid(&k.span, other, v, allowed));
                }
            }
        }
        if block_raws.is_empty() {
            return Err(self.invalid(
                &start,
                "block",
                "(missing)",
                "a campaign needs at least one `[[block]]` with a `name` and its axes",
            ));
        }
        let mut blocks: Vec<Block> = Vec::new();
        for (k, b) in block_raws {
            let block = self.block(b, k, replicas, warm.clone())?;
            if let Some(prev) = blocks.iter().find(|p| p.name == block.name) {
                return Err(self.invalid(
                    &block.loc,
                    "name",
                    format!("{:?}", block.name),
                    format!(
                        "block names must be unique: `{}` is already used at line {}",
                        prev.name,
                        self.line(&prev.loc)
                    ),
                ));
            }
            blocks.push(block);
        }
        let points = self.expand(&base, &blocks)?;
        Ok(Campaign { name, path: Default::default(), version, settings, points })
    }

    fn expand(&self, base: &[Setting], blocks: &[Block]) -> R<Vec<Point>> {
        let mut total: usize = 0;
        for b in blocks {
            let n = b.factors.iter().try_fold(b.replicas as usize, |acc, f| acc.checked_mul(f.len()));
            total = match n.and_then(|n| total.checked_add(n)) {
                Some(t) if t <= MAX_POINTS => t,
                _ => {
                    return Err(self.invalid(
                        &b.loc,
                        "block",
                        format!("{:?}", b.name),
                        format!("the campaign expands to more than {MAX_POINTS} points"),
                    ))
                }
            };
        }
        let defaults = match serde_json::to_value(Params::default()) {
            Ok(serde_json::Value::Object(m)) => m,
            _ => serde_json::Map::new(),
        };
        let mut points = Vec::with_capacity(total);
        // key → (index in `points`, location)
        let mut seen: HashMap<String, (usize, Span)> = HashMap::new();
        for block in blocks {
            let first = points.len();
            let combos = product(&block.factors);
            for replica in 0..block.replicas {
                for combo in &combos {
                    let mut json = defaults.clone();
                    let mut from: HashMap<&str, (usize, &Setting)> = HashMap::new();
                    for (i, s) in base.iter().chain(&block.overrides).chain(combo.iter().copied()).enumerate() {
                        json.insert(s.key.clone(), s.value.json());
                        from.insert(&s.key, (i, s));
                    }
                    let loc = combo.last().map_or(block.loc.clone(), |s| s.span.clone());
                    let context = if combo.is_empty() {
                        format!(" (block `{}`)", block.name)
                    } else {
                        format!(" (block `{}`, point {})", block.name, coords_text(combo))
                    };
                    let mut params: Params = serde_json::from_value(serde_json::Value::Object(json)).map_err(|e| {
                        self.invalid_in(
                            &loc,
                            "params",
                            "?",
                            format!("cannot build the parameters: {e}"),
                            context.clone(),
                        )
                    })?;
                    if let Err(e) = params.validate() {
                        return Err(self.param_error(e, &from, block, context));
                    }
                    let key = point_key(&params, replica);
                    params.seed = seed_from_key(&key);
                    if let Some((first, first_loc)) = seen.get(&key) {
                        let p: &Point = &points[*first];
                        let what = if p.coords.is_empty() {
                            String::new()
                        } else {
                            format!(
                                " ({})",
                                p.coords
                                    .iter()
                                    .map(|(k, v)| format!("{k} = {}", display_f64(*v)))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )
                        };
                        let last = combo.last().map_or("block", |s| s.key.as_str());
                        return Err(self.invalid_in(
                            &loc,
                            last,
                            combo.last().map_or(String::from("-"), |s| s.value.to_string()),
                            format!(
                                "duplicate point: same parameters and replica {replica} as the point of block `{}`{what} at line {}; every point must be distinct (use `replicas` for repeats)",
                                p.block,
                                self.line(first_loc)
                            ),
                            context,
                        ));
                    }
                    seen.insert(key.clone(), (points.len(), loc));
                    let coords = combo.iter().map(|s| (s.key.clone(), s.value.as_f64())).collect::<BTreeMap<_, _>>();
                    points.push(Point { key, replica, block: block.name.clone(), params, coords, warm_from: None });
                }
            }
            if let Some(dir) = block.warm {
                self.chain(&mut points[first..], dir, block)?;
            }
        }
        Ok(points)
    }
}

/// The full product of the factors, first factor outermost.
fn product(factors: &[Factor]) -> Vec<Vec<&Setting>> {
    let mut combos: Vec<Vec<&Setting>> = vec![Vec::new()];
    for f in factors {
        combos = combos
            .iter()
            .flat_map(|c| {
                f.iter().map(move |assign| {
                    let mut next = c.clone();
                    next.extend(assign.iter());
                    next
                })
            })
            .collect();
    }
    combos
}
