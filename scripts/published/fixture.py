"""Cuts the first steps of a published-code record (`drive.py`'s events.jsonl) into the CSV the
differential test of moseac-sched reads (crates/moseac-sched/tests/it/published_schedule.rs).

    python scripts/published/fixture.py EVENTS.jsonl --through 30000 --out FIXTURE.csv

One row an event, in order: `kind` (episode, check or raise), `step`, and the event's fields
(`steps`, `shaped_return`, `published_average` for an episode; `n`, `downtrend` for a check;
`gain`, `gain_eps` for a raise), empty where they do not apply. Floats are written as Python's
repr, the shortest decimal that reads back to the same f64.
"""

import argparse
import csv
import json

FIELDS = ["kind", "step", "steps", "shaped_return", "published_average", "n", "downtrend", "gain", "gain_eps"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("events")
    parser.add_argument("--through", type=int, required=True, help="the last training step kept")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    with open(args.events) as f, open(args.out, "w", newline="") as out:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(FIELDS)
        for line in f:
            event = json.loads(line)
            if event["step"] > args.through:
                break
            row = []
            for key in FIELDS:
                value = event.get(key, "")
                if isinstance(value, bool):
                    value = "true" if value else "false"
                elif isinstance(value, float):
                    value = repr(value)
                row.append(value)
            writer.writerow(row)


if __name__ == "__main__":
    main()
