from qlap_cli.entry import main

main()
