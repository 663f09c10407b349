"""Studies of many runs: the reproduction of the paper's section IV (``reproduce``), its
report (``report``) and figures (``figures``), the keys of its runs (``keys``) and the
process pool that runs them (``runner``)."""
