"""Instance segmentation backends behind one interface (geometric, grounded_sam)."""
