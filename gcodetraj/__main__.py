from gcodetraj.cli import main

main()
