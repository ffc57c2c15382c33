"""Reference rainflow counts from the Python `rainflow` package (independent implementation).

Regenerate with:  pip install rainflow==3.3.0 && python3 make_rainflow_reference.py
Writes, per case, <case>_signal.csv (one sample per line) and <case>_cycles.csv
(range,mean,count,start,end from rainflow.extract_cycles, in its order).
Floats are written with repr(), which Rust's str::parse::<f64> reads back exactly.
"""
import math
import random

import rainflow

assert rainflow.__version__ == "3.3.0", rainflow.__version__


def float_walk_sine(rng, n=1500):
    walk, out = 0.0, []
    for i in range(n):
        walk += rng.uniform(-1.0, 1.0)
        out.append(round(walk + 5.0 * math.sin(2 * math.pi * i / 37.3), 4))
    return out


def integer_walk(rng, n=800):
    # Steps in {-2..2}: many plateaus (zero steps) and equal ranges (ties X == Y).
    walk, out = 0, []
    for _ in range(n):
        walk += rng.randint(-2, 2)
        out.append(float(walk))
    return out


def main():
    rng = random.Random(20261215)
    cases = {"float_walk_sine": float_walk_sine(rng), "integer_walk": integer_walk(rng)}
    for name, signal in cases.items():
        with open(f"{name}_signal.csv", "w") as f:
            f.write("value\n")
            for x in signal:
                f.write(repr(x) + "\n")
        with open(f"{name}_cycles.csv", "w") as f:
            f.write("range,mean,count,start,end\n")
            for rng_, mean, count, i0, i1 in rainflow.extract_cycles(signal):
                f.write(f"{rng_!r},{mean!r},{count!r},{i0},{i1}\n")


if __name__ == "__main__":
    main()
