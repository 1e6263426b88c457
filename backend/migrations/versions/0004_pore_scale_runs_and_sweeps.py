"""pore-scale runs, sweeps, job requeue fields

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-12 23:45:41.551094
"""
import sqlalchemy as sa
from alembic import op

revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('sweeps',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('base_parameters', sa.JSON(), nullable=False),
    sa.Column('varied', sa.JSON(), nullable=False),
    sa.Column('n_points', sa.Integer(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('owner_id', sa.Integer(), nullable=True),
    sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id')
    )
    with op.batch_alter_table('sweeps', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_sweeps_owner_id'), ['owner_id'], unique=False)

    op.create_table('simulations',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('job_id', sa.Integer(), nullable=False),
    sa.Column('parameters', sa.JSON(), nullable=False),
    sa.Column('parameters_sha256', sa.String(length=64), nullable=False),
    sa.Column('estimate', sa.JSON(), nullable=False),
    sa.Column('parent_id', sa.Integer(), nullable=True),
    sa.Column('sweep_id', sa.Integer(), nullable=True),
    sa.Column('sweep_point', sa.JSON(), nullable=True),
    sa.Column('results_path', sa.String(length=500), nullable=False),
    sa.Column('steps_done', sa.Integer(), nullable=False),
    sa.Column('n_steps', sa.Integer(), nullable=False),
    sa.Column('n_particles', sa.Integer(), nullable=False),
    sa.Column('simulated_time_s', sa.Float(), nullable=True),
    sa.Column('particle_steps_per_s', sa.Float(), nullable=True),
    sa.Column('checkpoint_step', sa.Integer(), nullable=True),
    sa.Column('resumed_from_steps', sa.JSON(), nullable=False),
    sa.Column('summary', sa.JSON(), nullable=True),
    sa.Column('cell_fit', sa.JSON(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('owner_id', sa.Integer(), nullable=True),
    sa.ForeignKeyConstraint(['job_id'], ['jobs.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['parent_id'], ['simulations.id'], ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['sweep_id'], ['sweeps.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('job_id')
    )
    with op.batch_alter_table('simulations', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_simulations_owner_id'), ['owner_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_simulations_parameters_sha256'), ['parameters_sha256'],
                              unique=False)
        batch_op.create_index(batch_op.f('ix_simulations_parent_id'), ['parent_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_simulations_sweep_id'), ['sweep_id'], unique=False)

    op.create_table('simulation_series',
    sa.Column('simulation_id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=64), nullable=False),
    sa.Column('dtype', sa.String(length=16), nullable=False),
    sa.Column('length', sa.Integer(), nullable=False),
    sa.Column('data', sa.LargeBinary(), nullable=False),
    sa.ForeignKeyConstraint(['simulation_id'], ['simulations.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('simulation_id', 'name')
    )
    op.create_table('simulation_snapshots',
    sa.Column('simulation_id', sa.Integer(), nullable=False),
    sa.Column('index', sa.Integer(), nullable=False),
    sa.Column('t', sa.Float(), nullable=False),
    sa.Column('path', sa.String(length=500), nullable=False),
    sa.Column('n_particles', sa.Integer(), nullable=False),
    sa.Column('deposits', sa.Integer(), nullable=False),
    sa.ForeignKeyConstraint(['simulation_id'], ['simulations.id'], ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('simulation_id', 'index')
    )
    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('task_name', sa.String(length=100), nullable=True))
        batch_op.add_column(sa.Column('task_options', sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column('claim_token', sa.String(length=32), nullable=True))



def downgrade() -> None:
    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.drop_column('claim_token')
        batch_op.drop_column('task_options')
        batch_op.drop_column('task_name')

    op.drop_table('simulation_snapshots')
    op.drop_table('simulation_series')
    with op.batch_alter_table('simulations', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_simulations_sweep_id'))
        batch_op.drop_index(batch_op.f('ix_simulations_parent_id'))
        batch_op.drop_index(batch_op.f('ix_simulations_parameters_sha256'))
        batch_op.drop_index(batch_op.f('ix_simulations_owner_id'))

    op.drop_table('simulations')
    with op.batch_alter_table('sweeps', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_sweeps_owner_id'))

    op.drop_table('sweeps')
