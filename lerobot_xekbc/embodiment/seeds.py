"""An ensemble of embodiment models trained with different seeds: the spread of every score over the
seeds, and the ranking of robots with the robots it cannot tell apart reported as ties.

One trained model's energies move with its seed (InfoNCE leaves the offset free, and a short schedule
leaves the network where its initialisation started it), so a difference between two robots means
something only if it is larger than that movement. Per embodiment and method the ensemble gives the
mean over seeds and the sample standard deviation over seeds (``std``, ddof 1) of the raw mean energy,
of its gap to the human (robot mean minus human mean under the same model, which cancels the model's
offset) and of the human percentile, with their min and max. Robots are ranked by the mean gap; two
robots adjacent in that order are a **tie** when the mean over seeds of their gap difference is smaller
than that difference's spread (its std over seeds): paired by seed, so a shift that moves every score
under one seed's model alike is not taken for spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.embodiment.evaluate import HUMAN, GapEvaluation

TIE = "="
ORDER = "<"


@dataclass(frozen=True)
class SeedStat:
    """One score over the seeds: its values (one per seed) and their summary."""

    values: tuple[float, ...]

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def std(self) -> float:
        """Sample standard deviation over the seeds (ddof 1); 0 for a single seed."""
        return float(np.std(self.values, ddof=1)) if len(self.values) > 1 else 0.0

    @property
    def low(self) -> float:
        return float(np.min(self.values))

    @property
    def high(self) -> float:
        return float(np.max(self.values))

    def to_dict(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "min": self.low,
            "max": self.high,
            "per_seed": [float(v) for v in self.values],
        }

    def text(self, digits: int = 2) -> str:
        """``mean ± std`` (the std over seeds)."""
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


@dataclass(frozen=True)
class SeedSpread:
    """The gap evaluations of one set of motions under each seed's model (the first is the primary
    model's, the one the report, figures and recording show)."""

    seeds: tuple[int, ...]
    evaluations: tuple[GapEvaluation, ...]

    def __post_init__(self) -> None:
        if not self.evaluations or len(self.seeds) != len(self.evaluations):
            raise ValueError("a seed spread needs one evaluation per seed, and at least one")

    @property
    def count(self) -> int:
        return len(self.seeds)

    @property
    def primary(self) -> GapEvaluation:
        return self.evaluations[0]

    def energy(self, embodiment: str, method: str) -> SeedStat:
        """The mean energy (full model, counted frames) of one motion, per seed."""
        return SeedStat(tuple(e.mean(embodiment, method) for e in self.evaluations))

    def gap(self, embodiment: str, method: str) -> SeedStat:
        """The motion's mean energy minus the human's under the same seed's model."""
        return SeedStat(tuple(e.mean(embodiment, method) - e.human_mean() for e in self.evaluations))

    def percentile(self, embodiment: str, method: str) -> SeedStat:
        """The motion's human percentile under each seed's model and calibration."""
        return SeedStat(tuple(e.human_percentile(embodiment, method) for e in self.evaluations))

    def selection(self) -> dict[str, str]:
        """Phase d over the ensemble: per robot, the reconstruction with the lowest mean gap over seeds."""
        primary = self.primary
        return {r: min(primary.methods(r), key=lambda m: self.gap(r, m).mean) for r in primary.robots()}

    def ranking(self, method: str | None = None) -> list[list[str]]:
        """Robots from the smallest mean gap to the largest, for one method (default: the ensemble's
        selected reconstruction), as groups of robots tied with their neighbour."""
        chosen = self.selection()
        robots = [r for r in self.primary.robots() if (method or chosen[r]) in self.primary.methods(r)]
        stats = {r: self.gap(r, method or chosen[r]) for r in robots}
        ordered = sorted(robots, key=lambda r: stats[r].mean)
        groups: list[list[str]] = []
        for robot in ordered:
            if groups and self.tied(stats[groups[-1][-1]], stats[robot]):
                groups[-1].append(robot)
            else:
                groups.append([robot])
        return groups

    @staticmethod
    def tied(first: SeedStat, second: SeedStat) -> bool:
        """Two robots the seeds cannot tell apart: the mean of their per-seed difference is smaller than
        its spread (std over seeds). Paired by seed, so what moves both robots' scores alike under
        one seed's model (the human's mean, the model's offset) is not counted as spread."""
        difference = SeedStat(tuple(b - a for a, b in zip(first.values, second.values, strict=True)))
        return abs(difference.mean) < difference.std

    def order_holds(self, first: str, second: str, method: str) -> int:
        """In how many seeds ``first``'s gap is below ``second``'s."""
        a, b = self.gap(first, method).values, self.gap(second, method).values
        return int(sum(x < y for x, y in zip(a, b, strict=True)))

    def ranking_text(self, method: str | None = None) -> str:
        """``nao < amir = mh5 < lbr`` (``=``: a tie within the seed spread)."""
        return f" {ORDER} ".join(f" {TIE} ".join(group) for group in self.ranking(method))

    def rank_of(self, robot: str, method: str | None = None) -> str:
        """The robot's place (1 = smallest gap), ``2=`` when it shares the place with a tied robot."""
        place = 1
        for group in self.ranking(method):
            if robot in group:
                return f"{place}{TIE if len(group) > 1 else ''}"
            place += len(group)
        return "-"

    def methods_for_ranking(self) -> list[str]:
        """The methods every robot has (IK, JAM, IMK; not a dataset scored for one robot only)."""
        primary = self.primary
        methods = dict.fromkeys(m for r in primary.robots() for m in primary.methods(r))
        return [m for m in methods if all(m in primary.methods(r) for r in primary.robots())]

    def to_dict(self) -> dict:
        primary = self.primary
        return {
            "seeds": list(self.seeds),
            "spread": "std over seeds (ddof 1); min and max over seeds",
            "tie": "adjacent robots whose per-seed gap difference has a mean smaller than its std over seeds",
            "embodiments": {
                embodiment: {
                    method: {
                        "energy_mean": self.energy(embodiment, method).to_dict(),
                        "gap_to_human": self.gap(embodiment, method).to_dict(),
                        "human_percentile": self.percentile(embodiment, method).to_dict(),
                    }
                    for method in primary.methods(embodiment)
                }
                for embodiment in primary.embodiments
            },
            "selection": self.selection(),
            "ranking": {
                "selected": self.ranking(),
                **{method: self.ranking(method) for method in self.methods_for_ranking()},
            },
        }

    def markdown(self) -> str:
        """The spread table and the rankings with ties, for report.md."""
        primary = self.primary
        seeds = ", ".join(str(s) for s in self.seeds)
        lines = [
            f"### Over {self.count} seeds ({seeds})",
            "",
            "| embodiment | method | energy mean ± std (min .. max) | gap to human ± std | "
            "human percentile ± std (min .. max) |",
            "|---|---|---:|---:|---:|",
        ]
        for embodiment in primary.embodiments:
            for method in primary.methods(embodiment):
                energy, gap = self.energy(embodiment, method), self.gap(embodiment, method)
                pct = self.percentile(embodiment, method)
                label = "demonstrator" if embodiment == HUMAN else method
                lines.append(
                    f"| {embodiment} | {label} | {energy.text()} ({energy.low:.2f} .. {energy.high:.2f}) | "
                    f"{gap.text()} | {pct.text(0)} ({pct.low:.0f} .. {pct.high:.0f}) |"
                )
        lines += [
            "",
            "± is the sample standard deviation over the seeds. Robots are ranked by their mean gap; "
            f"'{TIE}' joins adjacent robots whose gap difference, taken seed by seed, has a mean smaller "
            "than its std over the seeds (a tie).",
            "Ranking over seeds, selected reconstructions: " + self.ranking_text(),
        ]
        for method in self.methods_for_ranking():
            groups = [r for group in self.ranking(method) for r in group]
            holds = ", ".join(
                f"{a} < {b} in {self.order_holds(a, b, method)}/{self.count}"
                for a, b in zip(groups, groups[1:], strict=False)
            )
            counted = f" ({holds} seeds)" if holds else ""
            lines.append(f"Ranking over seeds, {method.upper()}: {self.ranking_text(method)}{counted}")
        return "\n".join(lines) + "\n"
