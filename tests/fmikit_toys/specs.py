"""Build specs of the toy FMUs (sources in this folder, mavigc.fmi from src/)."""

from pathlib import Path

from mavigc.fmi.build import SRC, FmuSpec

TOYS = Path(__file__).resolve().parent

TOYLAG = FmuSpec("ToyLag", "toylag.fmu:ToyLagSlave", ("toylag", "mavigc.fmi"),
                 data=("toylag/data/*.toml",), source_roots=(TOYS, SRC))
# Same package and module names (toyhelper.constants, toyhelper.fmu), different GAIN.
CLASH_A = FmuSpec("ClashA", "toyhelper.fmu:ToyHelperSlave", ("toyhelper", "mavigc.fmi"),
                  source_roots=(TOYS / "clash_a", SRC))
CLASH_B = FmuSpec("ClashB", "toyhelper.fmu:ToyHelperSlave", ("toyhelper", "mavigc.fmi"),
                  source_roots=(TOYS / "clash_b", SRC))
# One variable of every kind the guards tell apart; fixed step 0.1 s.
GUARDTOY = FmuSpec("GuardToy", "guardtoy.fmu:GuardToySlave", ("guardtoy", "mavigc.fmi"),
                   source_roots=(TOYS, SRC))
