"""Studies of many runs: the reproduction of the paper's section IV (``reproduce``), its
report (``report``) and figures (``figures``), the keys of its runs (``keys``), the
process pool that runs them (``runner``), the baselines' table (``baselines``), and the
frequency response measured through the FMUs (``frequency_response``, figure ``bode``)."""
