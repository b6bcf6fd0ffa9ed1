-- Why an attempt did not resume its point's checkpoint (damaged, of other
-- parameters): the point restarted from scratch. NULL when there was nothing to report.
ALTER TABLE attempts ADD COLUMN warning TEXT;
