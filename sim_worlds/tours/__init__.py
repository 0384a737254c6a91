"""Tours: the generator that renders a drive, the on-disk format (``files``, readable without
MuJoCo), the truth rows (``truth``) and the per-frame masks and grids (``masks``)."""
