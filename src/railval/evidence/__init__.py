"""Audit evidence: every run an immutable BagIt bag that anyone can verify, reproduce
and, signed, trust (``docs/evidence.md``).

* :mod:`railval.evidence.bag`: writing a run's bag (:func:`write_bag`, :func:`pack`);
* :mod:`railval.evidence.archive`: reading one, folder or zip, never extracted to be
  read (:class:`BagFiles`, :class:`ArchivedRun`);
* :mod:`railval.evidence.sign`: Ed25519 key pairs and signatures (:func:`keygen`,
  :func:`sign_bag`);
* :mod:`railval.evidence.verify`: checksums, signature, and the bag against itself
  (:func:`verify`);
* :mod:`railval.evidence.reproduce`: the run again from the bag alone, everything
  compared (:func:`reproduce`);
* :mod:`railval.evidence.report`: the self-contained HTML report;
* :mod:`railval.evidence.sweep_bag`: a sweep's bag, every variant's run bag inside it
  with the sweep table and its report (:func:`~railval.evidence.sweep_bag.sweep_bag`).
"""

from railval.evidence.archive import ArchivedRun, BagFiles
from railval.evidence.bag import pack, write_bag
from railval.evidence.reproduce import Reproduction, reproduce, reproduce_sweep
from railval.evidence.sign import keygen, sign_bag
from railval.evidence.verify import Verification, verify

__all__ = [
    "ArchivedRun",
    "BagFiles",
    "Reproduction",
    "Verification",
    "keygen",
    "pack",
    "reproduce",
    "reproduce_sweep",
    "sign_bag",
    "verify",
    "write_bag",
]
