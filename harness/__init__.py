"""harness: the FMPy co-simulation master, the paper's scenarios and studies, and the CLI ``omnimav``."""
