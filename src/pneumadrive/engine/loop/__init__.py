"""The sampled-data loop: compiled per set of plug-ins (:mod:`.build`)."""
