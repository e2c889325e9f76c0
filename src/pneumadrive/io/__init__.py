"""Files: the compiled CSV writer (:mod:`~pneumadrive.io.csvformat`), reading a user's
files with limits (:mod:`~pneumadrive.io.files`), and output folders written whole or
not at all (:mod:`~pneumadrive.io.outfolder`)."""
