"""The loop outside the project's own master: the SSP export (``ssp``), third-party SSP
masters running it (``ssp_hosts``: fmpy.ssp, Ecos, libcosim), FMI cross-check artefacts
(``crosscheck``) and what a non-Python FMI host needs (``host_support``)."""
