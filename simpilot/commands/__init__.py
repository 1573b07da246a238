"""One module per command of the command line; each has `main(args) -> exit code`."""
