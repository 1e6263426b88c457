from worker.sph.cli import main

raise SystemExit(main())
