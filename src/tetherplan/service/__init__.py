"""The application service: plan, check, simulate, export and the wrist load as one set of functions, with the
process's work cells loaded once per cell file's content.  The CLI, ``serve``'s worker and the bench call it."""
