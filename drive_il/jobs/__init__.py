"""Jobs that survive: atomic outputs (:mod:`.files`), claimed folders with a lock and a progress manifest (:mod:`.folder`)."""
