"""Optional integrations with other tools (FMI, python-control, ...); each
module imports its extra only when used."""
