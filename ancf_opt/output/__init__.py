"""What a run leaves behind: result records (:mod:`.records`, the versioned JSON
documents), the registry of a solve's output files (:mod:`.registry`), the atomic writer
of every result set (:mod:`.files`), figures (:mod:`.plots`, :mod:`.animation`) and VTK
export (:mod:`.export`). May import every layer below it (up to :mod:`ancf_opt.scene`);
nothing below imports it.
"""
