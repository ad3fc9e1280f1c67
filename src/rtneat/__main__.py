from rtneat.cli import main

main()
