"""Learning: TD7 (SALE encoder, LAP replay) with the paper's changes; exploration noise."""
