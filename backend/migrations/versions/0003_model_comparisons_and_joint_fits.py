"""model comparisons and joint fits

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-12 22:36:43.406710
"""
import sqlalchemy as sa
from alembic import op

revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('joint_fits',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('job_id', sa.Integer(), nullable=False),
    sa.Column('model', sa.String(length=64), nullable=False),
    sa.Column('experiment_ids', sa.JSON(), nullable=False),
    sa.Column('success', sa.Boolean(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('report', sa.JSON(), nullable=False),
    sa.Column('owner_id', sa.Integer(), nullable=True),
    sa.ForeignKeyConstraint(['job_id'], ['jobs.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('job_id')
    )
    with op.batch_alter_table('joint_fits', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_joint_fits_model'), ['model'], unique=False)
        batch_op.create_index(batch_op.f('ix_joint_fits_owner_id'), ['owner_id'], unique=False)

    op.create_table('model_comparisons',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('job_id', sa.Integer(), nullable=False),
    sa.Column('experiment_id', sa.Integer(), nullable=False),
    sa.Column('best_model', sa.String(length=100), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('report', sa.JSON(), nullable=False),
    sa.Column('owner_id', sa.Integer(), nullable=True),
    sa.ForeignKeyConstraint(['experiment_id'], ['experiments.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['job_id'], ['jobs.id'], ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['owner_id'], ['users.id'], ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('job_id')
    )
    with op.batch_alter_table('model_comparisons', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_model_comparisons_experiment_id'), ['experiment_id'],
                              unique=False)
        batch_op.create_index(batch_op.f('ix_model_comparisons_owner_id'), ['owner_id'], unique=False)



def downgrade() -> None:
    with op.batch_alter_table('model_comparisons', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_model_comparisons_owner_id'))
        batch_op.drop_index(batch_op.f('ix_model_comparisons_experiment_id'))

    op.drop_table('model_comparisons')
    with op.batch_alter_table('joint_fits', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_joint_fits_owner_id'))
        batch_op.drop_index(batch_op.f('ix_joint_fits_model'))

    op.drop_table('joint_fits')
