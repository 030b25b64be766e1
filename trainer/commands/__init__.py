"""One module per `era` verb the trainer contributes, each thin: parse the flags, call the core, report."""
