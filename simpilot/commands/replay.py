"""`simpilot replay LOG.mcap`: a run's log in the Rerun viewer (spawned), written to an .rrd (`--save`) or
served to the web viewer (`--web`), with the run's blueprint; `--replicas A:B` chooses the replicas."""

from __future__ import annotations

import argparse
import threading

from ..errors import SimpilotError
from ..resources import size_text


def main(args: argparse.Namespace) -> int:
    if args.save is not None and args.web:
        raise SimpilotError("replay: --save and --web conflict (write a file or serve the web viewer)")
    from ..viewers.rerun_replay import LOCAL, Replay  # rerun is imported by the commands that draw with it only

    replay = Replay(args.log, args.replicas)
    c = replay.stream
    what = f"{c.n_ticks} tick(s) of {c.replicas.size} replica(s) of {args.log}"
    if args.save is not None:
        path = replay.save(args.save, args.overwrite)
        print(f"wrote {path} ({what}, {size_text(path.stat().st_size)})")
    elif args.web:
        try:
            url = replay.serve(args.bind)
            print(f"serving {what} in the web viewer at {url}, listening on {args.bind} only"
                  f"{'' if args.bind == LOCAL else ' (every interface this address reaches)'} (Ctrl-C stops)", flush=True)
            threading.Event().wait()  # until Ctrl-C or SIGTERM
        finally:
            replay.close()
    else:
        replay.spawn()
        print(f"sent {what} to the Rerun viewer")
    return 0
