-- Warm starts along a campaign axis (`warm_start` in the campaign file).
-- points.warm_from: the predecessor fixed at expansion (NULL: the point is planned cold);
-- points.warm_source / warm_note: what the point's first attempt actually did (the
-- predecessor whose final state it started from, NULL for cold) and why a planned
-- warm start ran cold; copied into the result row when the point finishes.
ALTER TABLE points ADD COLUMN warm_from TEXT;
ALTER TABLE points ADD COLUMN warm_source TEXT;
ALTER TABLE points ADD COLUMN warm_note TEXT;
ALTER TABLE results ADD COLUMN warm_from TEXT;
ALTER TABLE results ADD COLUMN warm_note TEXT;
