from thinwall_cli.cli import main

main()
