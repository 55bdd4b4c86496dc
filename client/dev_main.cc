#include <cstdio>
#include <cstdlib>
#include "sim/env.h"
using namespace vicx::sim;
int main(int argc, char** argv) {
  EnvOptions o; o.task = "reach";
  auto env = Env::Create(o);
  auto& e = **env;
  mjModel* m = const_cast<mjModel*>(e.model()); mjData* d = e.data();
  double guess[7] = {atof(argv[1]), atof(argv[2]), atof(argv[3]), atof(argv[4]), atof(argv[5]), atof(argv[6]), atof(argv[7])};
  double k = atof(argv[8]);
  mj_resetData(m, d);
  for (int j=0;j<7;++j) d->qpos[j] = guess[j];
  mj_forward(m,d);
  auto h = e.Hand(); printf("FK hand %.3f %.3f %.3f\n", h[0],h[1],h[2]);
  double home[7]; for (int j=0;j<7;++j) home[j]=guess[j];
  for (int it = 0; it < 5; ++it) {
    for (int j=0;j<7;++j) { m->qpos_spring[j] = home[j]; m->jnt_stiffness[j] = k; }
    mj_resetData(m, d);
    for (int j=0;j<7;++j) d->qpos[j] = home[j];
    int mid = m->body_mocapid[mj_name2id(m, mjOBJ_BODY, "mocap")];
    for (int s=0;s<2000;++s){ d->mocap_pos[3*mid]=0; d->mocap_pos[3*mid+1]=0.6; d->mocap_pos[3*mid+2]=0.2;
      d->mocap_quat[4*mid]=0.7071; d->mocap_quat[4*mid+1]=0; d->mocap_quat[4*mid+2]=0.7071; d->mocap_quat[4*mid+3]=0; mj_step(m,d);}
    for (int j=0;j<7;++j) { home[j]=d->qpos[j]; printf("%.4f, ", home[j]); }
    h = e.Hand(); printf(" hand %.3f %.3f %.3f\n", h[0],h[1],h[2]);
  }
  return 0;
}
