"""The studies' reports: the main job's tables and pictures (``experiment``), a sweep's results and
report (``sweep``), and the plots they share (``plots``, matplotlib imported only there)."""
