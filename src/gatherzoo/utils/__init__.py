"""Helpers with no mission knowledge, shared by every layer: bounded caches (:mod:`.caching`),
processes and Ray tasks over independent items (:mod:`.parallel`), where the project's scenario
and map files are (:mod:`.project_files`), checks of user input (:mod:`.checks`) and output
helpers (:mod:`.io`)."""
