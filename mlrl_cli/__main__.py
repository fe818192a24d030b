"""`python -m mlrl_cli`: the `mlrl` command line."""
from mlrl_cli.cli import main

main()
