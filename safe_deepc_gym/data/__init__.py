"""Input-output data for data-driven control: collection, Hankel matrices, checks, storage.

This room imports neither environments nor planning nor control.

Public API
----------
:class:`IOData`
    Frozen container ``u`` (T, n_u), ``y`` (T, n_y), ``dt``, ``starts`` (experiments), metadata.
:func:`collect_data`
    Persistently exciting data from a Gymnasium environment (uniform / PRBS / multisine in ``U``,
    optional stabilising pre-controller with dither, terminations split experiments).
:func:`hankel_matrix`, :func:`page_matrix`, :func:`mosaic_hankel`, :func:`hankel_blocks`
    Block-Hankel matrices (Sec. 2.1) and the ``U_p, Y_p, U_f, Y_f`` split (Sec. 5.1).
:func:`check_data`, :func:`check_length`, :func:`check_persistency_of_excitation`
    Length condition, Definition 2.1 and lag detection (also :func:`check_lag`,
    :func:`required_length`, :func:`estimate_order`); failures raise ``ValueError`` subclasses.
:func:`save_data`, :func:`load_data`
    ``.npz`` storage without pickle, versioned and shape-checked.
"""

from safe_deepc_gym.data.collect import InputSampler, collect_data, excitation_signal
from safe_deepc_gym.data.excitation import (
    check_data,
    check_int,
    check_lag,
    check_length,
    check_persistency_of_excitation,
    estimate_order,
    min_data_length,
    numerical_rank,
    required_length,
    select_rank,
)
from safe_deepc_gym.data.hankel import (
    HankelBlocks,
    hankel_blocks,
    hankel_matrix,
    mosaic_hankel,
    page_matrix,
)
from safe_deepc_gym.data.hold import QuadAttitudeLoop, hold_position, quad_hold_position
from safe_deepc_gym.data.iodata import (
    CollectionError,
    DataError,
    DataFormatError,
    DataLengthError,
    ExcitationError,
    IOData,
    LagError,
)
from safe_deepc_gym.data.storage import FORMAT_VERSION, load_data, save_data

__all__ = [
    "FORMAT_VERSION",
    "CollectionError",
    "DataError",
    "DataFormatError",
    "DataLengthError",
    "ExcitationError",
    "HankelBlocks",
    "IOData",
    "InputSampler",
    "LagError",
    "QuadAttitudeLoop",
    "check_data",
    "check_int",
    "check_lag",
    "check_length",
    "check_persistency_of_excitation",
    "collect_data",
    "estimate_order",
    "excitation_signal",
    "hankel_blocks",
    "hankel_matrix",
    "hold_position",
    "load_data",
    "min_data_length",
    "mosaic_hankel",
    "numerical_rank",
    "page_matrix",
    "quad_hold_position",
    "required_length",
    "select_rank",
    "save_data",
]
