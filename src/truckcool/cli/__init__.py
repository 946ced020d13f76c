"""The ``truckcool`` command line: one module per subcommand family, registered in ``main``."""
