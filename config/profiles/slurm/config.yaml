# Snakemake profile: every job of the workflow is one SLURM job
# (snakemake-executor-plugin-slurm, `pip install -e '.[slurm]'`).
#   snakemake --profile config/profiles/slurm [--configfile config/profiles/paper.yaml]
# Each evolutionary run (rule evolve_run, thesis S5.1: one independent AFPO
# trial per seed) is its own job; its threads, mem_mb and runtime (minutes,
# scaled from generations x population x seconds) are declared in
# workflow/rules/generator.smk and passed to sbatch as
# --cpus-per-task / --mem / --time. See config/profiles/README.md for what to
# change on a real cluster (account, partition) and for Kubernetes.
executor: slurm
jobs: 100                   # SLURM jobs in flight at once (paper scale: 100 runs)
latency-wait: 60            # shared file systems can be slow to show outputs
retries: 1                  # a killed run resumes from its checkpoint (generator.smk)
rerun-incomplete: true
printshellcmds: true
keep-going: true            # one failed run never stops the others
# Fallbacks for rules that declare nothing; a rule's own threads/resources win.
default-resources:
  mem_mb: 1000
  runtime: 30               # minutes
  # slurm_account: "<your account>"      # sbatch -A
  # slurm_partition: "<your partition>"  # sbatch -p (else the cluster's default partition)
# Per-rule overrides, e.g. a longer wall time for paper-scale runs:
# set-resources:
#   evolve_run:
#     runtime: 2880
#     slurm_partition: "long"
