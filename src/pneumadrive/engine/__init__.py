"""Running the drive: the closed and open loops (:mod:`~pneumadrive.engine.simulate`),
the compiled loop's templates and their build (:mod:`~pneumadrive.engine.loop`), the
steppable drive (:mod:`~pneumadrive.engine.steppable`), long runs streamed to disk
(:mod:`~pneumadrive.engine.stream`) and the opt-in forked compile
(:mod:`~pneumadrive.engine.ahead`)."""
