from mocapctl.cli import main

main()
