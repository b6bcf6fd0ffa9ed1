-- Run order = order in the campaign file (of its last launch), whatever the
-- order in which points were first stored.
ALTER TABLE points ADD COLUMN file_order BIGINT;
CREATE INDEX points_campaign_order ON points (campaign_id, file_order);
