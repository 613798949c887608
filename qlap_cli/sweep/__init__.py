"""Sweeps (``qlap compare``): the grid (:mod:`.plan`), one episode per worker job
(:mod:`.worker`), running and resuming (:mod:`.execute`), ``results.csv`` (:mod:`.results`),
and the tables and figures made from it (:mod:`.summary`, :mod:`.report`, :mod:`.figures`)."""
