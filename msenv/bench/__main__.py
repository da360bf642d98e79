from msenv.bench.cli import main

main()
