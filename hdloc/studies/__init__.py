"""The studies that drive the simulator, one room above the library: the main job
(:mod:`.experiment`), sweeps over many buildings on Ray (:mod:`.sweep`), their reports (tables and
plots, :mod:`.reports`), opening tours (:mod:`.tours`, the one place hdloc reaches ``sim_worlds``)
and the output folders they write (:mod:`.outputs`). The library below never imports this room."""
