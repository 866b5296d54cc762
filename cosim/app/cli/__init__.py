"""The command line: the parser and exit codes (`cli`), the sub-commands (`commands`, `runs`,
`sweep_commands`), the options they share (`options`), progress bars and checkpoints."""
