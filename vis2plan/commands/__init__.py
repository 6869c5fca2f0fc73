"""One module per command: ``add_parser(sub)`` (its argparse part, light to import) and
``run(args)``, which imports what the command needs and calls the library."""

#: the commands, in the order ``vis2plan --help`` lists them
COMMANDS = ("play", "symbolize", "graph", "export", "solve", "compare", "train", "plan", "eval", "demo", "report")
