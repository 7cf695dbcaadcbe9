"""Reading and writing: YAML schemas, task files, plan files, the on-disk cache, atomic writes."""
