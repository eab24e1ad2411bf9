"""The XLA flags the package sets: added where jaxlib knows them, never over the user's."""

import os

from mjx_harvest.xla_flags import jaxlib_version, with_default_flags


def test_cpu_flag_added_for_jaxlib_0_9():
    assert with_default_flags("", (0, 9)).split() == [
        "--xla_cpu_use_fusion_emitters=false", "--xla_gpu_triton_gemm_any=true"]


def test_user_choice_is_kept():
    flags = with_default_flags("--xla_cpu_use_fusion_emitters=true --foo=1", (0, 9))
    assert "--xla_cpu_use_fusion_emitters=false" not in flags
    assert flags.startswith("--xla_cpu_use_fusion_emitters=true --foo=1")


def test_no_flag_that_jaxlib_0_11_lacks():
    assert "--xla_cpu_use_fusion_emitters" not in with_default_flags("", (0, 11))


def test_the_package_set_the_flags_in_this_process():
    flags = os.environ["XLA_FLAGS"].split()
    assert ("--xla_cpu_use_fusion_emitters=false" in flags) == (jaxlib_version() < (0, 11))
