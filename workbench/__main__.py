from workbench.commands.cli import main

raise SystemExit(main())
