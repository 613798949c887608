from qlap_cli.cli import main

main()
