//! Warm-start chains fixed at expansion, and `Params::validate` errors located at
//! the key that set the value.

use super::*;

impl Reader<'_> {
    /// Fixes each point's predecessor of a `warm_start` block (at expansion, so
    /// that the same file always gives the same chains): the points with the
    /// same replica and the same parameters apart from `iv` and the stopping
    /// rules (`max_strain`, `min_average_strain`, `target_rel_err`, `transient_window`,
    /// `transient_tol`) form a chain ordered by `iv`; each point starts
    /// from its neighbour on the side `dir` names (the first of a chain runs cold).
    pub(super) fn chain(&self, points: &mut [Point], dir: WarmFrom, block: &Block) -> R<()> {
        let at = block.warm_at.clone().unwrap_or(block.loc.clone());
        if let Some(p) = points.iter().find(|p| p.params.iv.is_none()) {
            return Err(self.invalid_in(
                &at,
                "warm_start",
                "true",
                "warm starts chain imposed-pressure points along `iv`; an imposed-volume point (phi) would need an \
                 affine rescale of a jammed packing: set `warm_start = false` for this block",
                format!(" (block `{}`, point {})", block.name, p.label()),
            ));
        }
        let mut chains: BTreeMap<(u32, String), Vec<usize>> = BTreeMap::new();
        for (i, p) in points.iter().enumerate() {
            let mut free = p.params.clone();
            free.iv = None;
            let d = Params::default();
            free.max_strain = d.max_strain;
            free.min_average_strain = d.min_average_strain;
            free.target_rel_err = d.target_rel_err;
            free.transient_window = d.transient_window;
            free.transient_tol = d.transient_tol;
            chains.entry((p.replica, crate::campaign::key::canonical_text(&free))).or_default().push(i);
        }
        for members in chains.values_mut() {
            let iv = |i: &usize| points[*i].params.iv.unwrap_or(f64::NAN);
            // Descending I_v: each point follows the next higher one.
            members.sort_by(|a, b| iv(b).total_cmp(&iv(a)));
            if dir == WarmFrom::LowerIv {
                members.reverse();
            }
            for w in members.windows(2) {
                points[w[1]].warm_from = Some(points[w[0]].key.clone());
            }
        }
        Ok(())
    }

    /// Locates a `Params::validate` error at the key that set the value.
    pub(super) fn param_error(
        &self,
        e: ParamError,
        from: &HashMap<&str, (usize, &Setting)>,
        block: &Block,
        context: String,
    ) -> CampaignError {
        if e.key == "iv/phi" {
            return match (from.get("iv"), from.get("phi")) {
                (Some(iv), Some(phi)) => {
                    let (later, other) = if iv.0 > phi.0 { (iv.1, phi.1) } else { (phi.1, iv.1) };
                    self.invalid_in(
                        &later.span,
                        &later.key,
                        &later.value,
                        format!("{}; `{}` is also set (line {})", e.allowed, other.key, self.line(&other.span)),
                        context,
                    )
                }
                _ => self.invalid_in(&block.loc, "iv/phi", "(missing)", e.allowed, context),
            };
        }
        match from.get(e.key.as_str()) {
            Some((_, s)) => self.invalid_in(&s.span, &e.key, &e.value, e.allowed, context),
            None => {
                // The value is a default; the conflict comes from another key
                // (e.g. `sample_strain` > `max_strain`): point at the block.
                self.invalid_in(&block.loc, &e.key, format!("{} (default)", e.value), e.allowed, context)
            }
        }
    }
}
