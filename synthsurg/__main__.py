from synthsurg.cli import main

raise SystemExit(main())
